# Copyright 2026 pendulum_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The graph's events as ``diagnostic_msgs/DiagnosticArray``: firings, tables, trials.

One status per array, named ``pendulum/<source>``, with a readable ``message`` and
key/value pairs: what Foxglove's Diagnostics panels and ``ros2 topic echo`` show.
Each event that a reader rebuilds has its writer and its reader side by side here.
"""

from __future__ import annotations

from dataclasses import asdict, fields
import json

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from .messages import ns_to_time
from ..core.controller import Firing
from ..core.learning import Trial
from ..core.topics import JOINT_NAME


def status_array(
    stamp_ns: int, source: str, level: bytes, message: str, values: dict[str, str]
) -> DiagnosticArray:
    """Return one event of ``source`` at ``stamp_ns`` (ns) as a DiagnosticArray."""
    array = DiagnosticArray()
    array.header.stamp = ns_to_time(stamp_ns)
    array.status.append(
        DiagnosticStatus(
            level=level,
            name=f'pendulum/{source}',
            hardware_id=JOINT_NAME,
            message=message,
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )
    )
    return array


def event_values(array: DiagnosticArray, event: str) -> dict[str, str] | None:
    """Return the key/values of the array's status if it is an ``event``, else None."""
    if not array.status:
        return None
    values = {kv.key: kv.value for kv in array.status[0].values}
    return values if values.get('event') == event else None


def firing_event(firing: Firing, event: str, sample_ns: int) -> DiagnosticArray:
    """Return the feedforward node's event for ``firing``, decided on the sample ``sample_ns``."""
    values = {
        'event': event,
        'protocol': firing.protocol_name,
        'protocol_index': '' if firing.protocol_index is None else str(firing.protocol_index),
        'boundary_speed_rad_s': repr(firing.boundary_speed),
        'direction': str(firing.direction),
        'sample_time_ns': str(sample_ns),
        'crossing_time_ns': str(firing.crossing_time_ns),
        't1_s': repr(firing.t1),
        'tau_s': repr(firing.tau),
        'burn_start_ns': str(firing.burn_start_ns),
        'burn_end_ns': str(firing.burn_end_ns),
        'torque_Nm': repr(firing.torque),
        'burn_late_ns': str(firing.late_ns),
        'sigma_speed_rad_s': repr(firing.sigma_speed),
        'sigma_time_s': repr(firing.sigma_time),
    }
    speed = f"|theta'0| = {firing.boundary_speed:.3f} rad/s"
    if firing.protocol_index is None:
        line = f'{speed}: no protocol covers it, nothing fired'
    elif not firing.burns:
        line = f'{firing.protocol_name} (no burn) at {speed}'
    else:
        line = (
            f'{firing.protocol_name} at {speed}: burn {firing.torque:+g} N m for '
            f't1 = {firing.t1:.3f} s <= t - t_c < t1 + tau = {firing.t1 + firing.tau:.3f} s'
        )
    return status_array(sample_ns, 'feedforward', DiagnosticStatus.OK, f'{event}: {line}', values)


def read_firing_event(array: DiagnosticArray) -> tuple[int, Firing] | None:
    """Return (sample ns, Firing) of a 'fired' event, None for any other event (tables)."""
    values = event_values(array, 'fired')
    if values is None:
        return None
    firing = Firing(
        protocol_index=int(values['protocol_index']) if values['protocol_index'] else None,
        protocol_name=values['protocol'],
        boundary_speed=float(values['boundary_speed_rad_s']),
        direction=int(values['direction']),
        crossing_time_ns=int(values['crossing_time_ns']),
        t1=float(values['t1_s']),
        tau=float(values['tau_s']),
        burn_start_ns=int(values['burn_start_ns']),
        burn_end_ns=int(values['burn_end_ns']),
        torque=float(values['torque_Nm']),
        late_ns=int(values.get('burn_late_ns', '0')),
        sigma_speed=float(values.get('sigma_speed_rad_s', '0.0')),
        sigma_time=float(values.get('sigma_time_s', '0.0')),
    )
    return int(values['sample_time_ns']), firing


def trial_event(trial: Trial, bins_covered: int, bins: int) -> DiagnosticArray:
    """Return the learner's event for one stored trial: the Trial fields, plus coverage."""
    values = {key: json.dumps(value) for key, value in asdict(trial).items()}
    values.update(event='trial', bins_covered=str(bins_covered), bins=str(bins))
    if trial.caught:
        outcome = 'caught'
    else:
        outcome = 'lost, recovered' if trial.recovered else 'not caught'
    line = (
        f"trial {trial.index} ({trial.purpose}) at theta'0 = {trial.boundary_speed:+.3f} rad/s, "
        f't1 = {trial.t1:.4f} s, tau = {trial.tau:.4f} s: {outcome}'
    )
    good = trial.caught or trial.purpose == 'free'
    level = DiagnosticStatus.OK if good else DiagnosticStatus.WARN
    stamp_ns = int(round(trial.return_time * 1e9)) if trial.return_time else 0
    return status_array(stamp_ns, 'learner', level, line, values)


def read_trial_event(array: DiagnosticArray) -> dict | None:
    """Return the Trial fields of a 'trial' event (None for other events)."""
    values = event_values(array, 'trial')
    if values is None:
        return None
    return {field.name: json.loads(values[field.name]) for field in fields(Trial)}
