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
What happened in a recorded run: protocol firings (recorded or re-derived) and returns into view.

Read from the arrays of :func:`.run.load_run`: the firings from the recorded
firing events, or from the core trigger run on the recorded samples; every
return into view and whether it was a catch, from the samples alone.
"""

from __future__ import annotations

import numpy as np

from .run import RecordedRun
from ..core.controller import FeedforwardTrigger
from ..core.dynamics import angle_from_upright
from ..core.feedback import FeedbackRegion
from ..core.params import PendulumParams
from ..core.protocols import ProtocolTable
from ..core.sensing import Measurement
from ..core.simulator import CATCH_ANGLE_TOLERANCE, CATCH_RATE_TOLERANCE

GAP_PERIODS = 20  # missing ticks that count as "out of view"


def firing_windows(run: RecordedRun, params: PendulumParams, table: ProtocolTable) -> list:
    """
    Return each firing's crossing, burn on and off (ns), name, t1 and tau (s), speed (rad/s).

    The recorded firing events if the run has them, else the core trigger's
    firings on the recorded samples (:func:`derived_firings`).
    """
    if run.recorded_firings():
        return [
            {
                'crossing': int(e['crossing_time_ns']),
                'on': int(e['burn_start_ns']),
                'off': int(e['burn_end_ns']),
                'name': e.get('protocol', '?'),
                't1': float(e.get('t1_s', 'nan')),
                'tau': float(e.get('tau_s', 'nan')),
                'speed': float(e.get('boundary_speed_rad_s', 'nan')),
            }
            for e in run.recorded_firings()
        ]
    return [
        {
            'crossing': f.crossing_time_ns,
            'on': f.burn_start_ns,
            'off': f.burn_end_ns,
            'name': f.protocol_name,
            't1': f.t1,
            'tau': f.tau,
            'speed': f.boundary_speed,
        }
        for f in derived_firings(run, params, table)
    ]


def derived_firings(run: RecordedRun, params: PendulumParams, table: ProtocolTable) -> list:
    """Return the core trigger's firings on the recorded samples (what the node should do)."""
    trigger = FeedforwardTrigger(params, table)
    fired = []
    for t, theta, omega in zip(run.sample_ns.tolist(), run.theta.tolist(), run.omega.tolist()):
        outcome = trigger.on_sample(Measurement(int(t), theta, omega))
        if outcome.fired is not None:
            fired.append(outcome.fired)
    return fired


def visible_stretches(sample_ns: np.ndarray, period_ns: int) -> list[tuple[int, int]]:
    """
    Return (first, last) sample index of each stretch of samples in view.

    A gap of more than GAP_PERIODS ticks splits (an excursion out of view lasts
    hundreds of ticks; realtime jitter a few).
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
    Return every return into view, from the samples alone.

    ``caught`` if it came back in the feedback region and settled near upright
    (the simulator's tolerances) before leaving again.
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
