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
A recorded run as arrays: sensor samples, ground truth, commands, firings, catches.

Topic names follow the graph's contract (docs/graph.md); every piece is
optional, so a run with only ``/joint_states`` still yields samples, firings
(re-derived with the core trigger, marked ``derived``) and catches. Times are
integer ns of the messages' own ``header.stamp`` (the plant's time: sim time in
lockstep, system time in realtime); :attr:`RecordedRun.origin_ns` is the first
plant tick, so ``(t_ns - origin_ns) * 1e-9`` is run time in s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import operator
from pathlib import Path

import numpy as np

from ..core.topics import (
    COMMAND_PREFIX,
    DISTURBANCE_TOPIC,
    EVENTS_TOPIC,
    GROUND_TRUTH_TOPIC,
    JOINT_STATES_TOPIC,
    TABLE_TOPIC,
)
from .reader import iter_decoded, McapRun, open_run
from ..core.controller import FeedforwardTrigger
from ..core.dynamics import angle_from_upright
from ..core.feedback import FeedbackRegion
from ..core.params import PendulumParams
from ..core.protocols import ProtocolTable, table_from_dict
from ..core.sensing import Measurement
from ..core.simulator import CATCH_ANGLE_TOLERANCE, CATCH_RATE_TOLERANCE

GAP_PERIODS = 20  # missing ticks that count as "out of view"
ANALYSED_TOPICS = {
    JOINT_STATES_TOPIC,
    GROUND_TRUTH_TOPIC,
    EVENTS_TOPIC,
    TABLE_TOPIC,
    DISTURBANCE_TOPIC,
}


def stamp_ns(header: dict) -> int:
    return header['stamp']['sec'] * 1_000_000_000 + header['stamp']['nanosec']


@dataclass
class Commands:
    """One controller's answers: stamp (ns), effort (N m), next switch (ns, -1 = none)."""

    stamp_ns: np.ndarray
    effort: np.ndarray
    next_switch_ns: np.ndarray
    log_time: np.ndarray


@dataclass
class RecordedRun:
    mcap: McapRun
    sample_ns: np.ndarray  # /joint_states stamps
    theta: np.ndarray
    omega: np.ndarray
    truth_ns: np.ndarray  # ground truth stamps (empty if not recorded)
    truth_theta: np.ndarray
    truth_omega: np.ndarray
    truth_torque: np.ndarray  # torque held over the tick, N m
    commands: dict[str, Commands] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)  # decoded event key/values, in order
    tables: list[tuple[int, str]] = field(default_factory=list)  # (log time, YAML text)
    kicks: list[tuple[int, float]] = field(default_factory=list)  # (stamp ns, delta omega)

    @property
    def origin_ns(self) -> int:
        candidates = [a[0] for a in (self.truth_ns, self.sample_ns) if len(a)]
        return int(min(candidates)) if candidates else 0

    def recorded_firings(self) -> list[dict]:
        return [e for e in self.events if e.get('event') == 'fired']


_LOG_TIME = operator.itemgetter(2)  # Message.log_time
FAST_TYPES = {
    'sensor_msgs/msg/JointState',
    'trajectory_msgs/msg/JointTrajectory',
}  # columnar decoding (.columns)


def load_run(path: str | Path, fast: bool = True) -> RecordedRun:
    """
    The run at ``path`` as arrays. JointState and JointTrajectory topics go through the
    columnar fast path (:mod:`.columns`) unless ``fast`` is False (then every message is
    decoded to a dict by the reference decoder, :mod:`.cdr`); both give the same run.
    """
    mcap = open_run(path)
    wanted = set(ANALYSED_TOPICS) | {t for t in mcap.topics() if t.startswith(COMMAND_PREFIX)}
    by_channel: dict[int, list] = {c.id: [] for c in mcap.channels.values() if c.topic in wanted}
    for message in mcap.messages:
        bucket = by_channel.get(message.channel_id)
        if bucket is not None:
            bucket.append(message)
    samples, truth, kicks, events, tables = [], [], [], [], []
    commands: dict[str, list] = {}
    slow: set[str] = set()
    for channel_id, messages in by_channel.items():
        channel = mcap.channels[channel_id]
        type_name = mcap.type_of(channel)
        topic = channel.topic
        fast_topic = topic in (JOINT_STATES_TOPIC, GROUND_TRUTH_TOPIC) or topic.startswith(
            COMMAND_PREFIX
        )
        if not (fast and fast_topic and type_name in FAST_TYPES):
            slow.add(topic)
            continue
        messages.sort(key=_LOG_TIME)
        columns = _columns(mcap, channel, messages)
        if type_name == 'sensor_msgs/msg/JointState':
            _joint_state_rows(topic, columns, samples, truth)
        else:
            name = topic[len(COMMAND_PREFIX):] if topic.startswith(COMMAND_PREFIX) else topic
            part = _command_rows(
                columns, np.fromiter(map(_LOG_TIME, messages), np.int64, len(messages))
            )
            if part is not None:
                commands.setdefault(name, []).append(part)
    if slow:
        for message, channel, value in iter_decoded(mcap, slow):
            _decoded_row(
                channel.topic, message, value, samples, truth, kicks, events, tables, commands
            )
    sample_ns, theta, omega = _sorted(samples, 2)
    truth_ns, truth_theta, truth_omega, truth_torque = _sorted(truth, 3)
    return RecordedRun(
        mcap=mcap,
        sample_ns=sample_ns,
        theta=theta,
        omega=omega,
        truth_ns=truth_ns,
        truth_theta=truth_theta,
        truth_omega=truth_omega,
        truth_torque=truth_torque,
        commands={name: _commands(parts) for name, parts in commands.items()},
        events=events,
        tables=tables,
        kicks=kicks,
    )


def _columns(mcap: McapRun, channel, messages):
    from .columns import column_decoder_for
    from .reader import RecordingError

    schema = mcap.schemas.get(channel.schema_id)
    if schema is None:
        raise RecordingError(f'{mcap.path}: channel {channel.topic} has no schema')
    return column_decoder_for(schema.name, schema.data.decode()).decode([m.data for m in messages])


def _sorted(parts: list, values: int) -> tuple:
    """
    Rows -- (stamp, v1, ...) tuples from the reference path, or tuples of arrays from the fast
    path -- as (int64 stamps, float arrays...), sorted by stamp, then by value (as sorted tuples).
    """
    arrays = [part for part in parts if isinstance(part[0], np.ndarray)]
    tuples = [part for part in parts if not isinstance(part[0], np.ndarray)]
    if tuples:
        columns = list(zip(*tuples))
        arrays.append(
            tuple(np.array(c, dtype=np.int64 if i == 0 else float) for i, c in enumerate(columns))
        )
    if not arrays:
        return (np.zeros(0, dtype=np.int64),) + tuple(np.zeros(0) for _ in range(values))
    columns = [np.concatenate([a[i] for a in arrays]) for i in range(values + 1)]
    order = np.lexsort(tuple(columns[::-1]))
    return tuple(c[order].astype(np.int64 if i == 0 else float) for i, c in enumerate(columns))


def _joint_state_rows(topic: str, columns, samples: list, truth: list) -> None:
    from .columns import stamps_ns

    if columns.n == 0:
        return
    stamps = stamps_ns(columns)
    position, velocity = columns.first('position'), columns.first('velocity')
    if topic == JOINT_STATES_TOPIC:
        keep = (columns.count('position') > 0) & (columns.count('velocity') > 0)
        samples.append((stamps[keep], position[keep], velocity[keep]))
    else:
        truth.append((stamps, position, velocity, columns.first('effort')))


def _command_rows(columns, log_time: np.ndarray):
    from .columns import stamps_ns

    if columns.n == 0:
        return None
    points = columns.count('points')
    keep = (points > 0) & (columns.count('points[0].effort') > 0)
    if not keep.any():
        return None
    stamps = stamps_ns(columns)
    effort = columns.first('points[0].effort')
    next_ns = np.full(columns.n, -1, dtype=np.int64)
    if 'points[1].time_from_start.sec' in columns:
        offset = stamps_ns(columns, 'points[1].time_from_start')
        next_ns = np.where(points > 1, stamps + offset, -1)
    return stamps[keep], effort[keep], next_ns[keep], log_time[keep]


def _commands(parts: list) -> Commands:
    """One source's commands in log-time order (ties in file order, as the reference path gives them)."""
    arrays = [part for part in parts if isinstance(part[0], np.ndarray)]
    tuples = [part for part in parts if not isinstance(part[0], np.ndarray)]
    if tuples:
        arrays.append(
            tuple(
                np.array(c, dtype=float if i == 1 else np.int64)
                for i, c in enumerate(zip(*tuples))
            )
        )
    columns = [np.concatenate([a[i] for a in arrays]) for i in range(4)]
    order = np.argsort(columns[3], kind='stable')
    return Commands(
        *(c[order].astype(float if i == 1 else np.int64) for i, c in enumerate(columns))
    )


def _decoded_row(topic, message, value, samples, truth, kicks, events, tables, commands) -> None:
    """One message decoded by the reference decoder (dict) into the run's rows."""
    if topic == JOINT_STATES_TOPIC:
        if value['position'] and value['velocity']:
            samples.append((stamp_ns(value['header']), value['position'][0], value['velocity'][0]))
    elif topic == GROUND_TRUTH_TOPIC:
        effort = value['effort'][0] if value['effort'] else np.nan
        truth.append(
            (stamp_ns(value['header']), value['position'][0], value['velocity'][0], effort)
        )
    elif topic.startswith(COMMAND_PREFIX):
        points = value.get('points') or []
        if not points or not points[0]['effort']:
            return
        stamp = stamp_ns(value['header'])
        next_ns = -1
        if len(points) > 1:
            offset = points[1]['time_from_start']
            next_ns = stamp + offset['sec'] * 1_000_000_000 + offset['nanosec']
        commands.setdefault(topic[len(COMMAND_PREFIX):], []).append(
            (stamp, points[0]['effort'][0], next_ns, message.log_time)
        )
    elif topic == EVENTS_TOPIC:
        for status in value.get('status', []):
            entry = {kv['key']: kv['value'] for kv in status.get('values', [])}
            entry['message'] = status.get('message', '')
            events.append(entry)
    elif topic == TABLE_TOPIC:
        tables.append((message.log_time, value.get('data', '')))
    elif topic == DISTURBANCE_TOPIC:
        if value.get('velocity'):
            kicks.append((stamp_ns(value['header']), value['velocity'][0]))


def recorded_table(run: RecordedRun) -> ProtocolTable | None:
    """The first protocol table the run carries on its table topic, if any."""
    import yaml

    for _, text in run.tables:
        try:
            return table_from_dict(yaml.safe_load(text), 'recorded table')
        except Exception:  # a refused table is part of the record, not a table to use
            continue
    return None


def derived_firings(run: RecordedRun, params: PendulumParams, table: ProtocolTable) -> list:
    """Firings the core trigger makes on the recorded samples (what the node should have done)."""
    trigger = FeedforwardTrigger(params, table)
    fired = []
    for t, theta, omega in zip(run.sample_ns.tolist(), run.theta.tolist(), run.omega.tolist()):
        outcome = trigger.on_sample(Measurement(int(t), theta, omega))
        if outcome.fired is not None:
            fired.append(outcome.fired)
    return fired


def visible_stretches(sample_ns: np.ndarray, period_ns: int) -> list[tuple[int, int]]:
    """
    (first, last) sample index of each run of samples; a gap of more than GAP_PERIODS ticks splits
    (an excursion out of view lasts hundreds of ticks; realtime jitter a few).
    """
    if len(sample_ns) == 0:
        return []
    breaks = np.flatnonzero(np.diff(sample_ns) > GAP_PERIODS * period_ns)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(sample_ns) - 1]])
    return list(zip(starts.tolist(), ends.tolist()))


def catches(
    run: RecordedRun, params: PendulumParams, region: FeedbackRegion | None = None
) -> list[dict]:
    """
    Every return into view, from the samples alone; ``caught`` if it came back in the
    feedback region and settled near upright (the simulator's tolerances) before leaving again.
    """
    region = region or FeedbackRegion.for_params(params)
    result = []
    stretches = visible_stretches(run.sample_ns, params.control_period_ns)
    origin = run.origin_ns
    for number, (first, last) in enumerate(stretches):
        if (
            number == 0
            and first == 0
            and (len(run.truth_ns) == 0 or run.sample_ns[0] <= run.truth_ns[0])
        ):
            continue  # the run started in view: not a return
        theta, omega = run.theta[first:last + 1], run.omega[first:last + 1]
        settled = (np.abs(angle_from_upright(theta)) <= CATCH_ANGLE_TOLERANCE) & (
            np.abs(omega) <= CATCH_RATE_TOLERANCE
        )
        settled_at = int(np.argmax(settled)) if settled.any() else None
        in_region = bool(region.contains(theta[0], omega[0]))
        result.append(
            {
                't': (int(run.sample_ns[first]) - origin) * 1e-9,
                'theta': float(theta[0]),
                'omega': float(omega[0]),
                'in_feedback_region': in_region,
                'caught': in_region and settled_at is not None,
                'settled_at': None
                if settled_at is None
                else (int(run.sample_ns[first + settled_at]) - origin) * 1e-9,
                'left_again': last < len(run.sample_ns) - 1,
            }
        )
    return result
