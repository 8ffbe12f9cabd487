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
Rebuild a run's result from what the node graph published (ROS-free).

The graph's record is the plant's ground truth per tick (t, theta unwrapped,
theta', applied torque), its sensor samples and the feedforward events. From
them this module derives each tick's :class:`~pendulum_ros.core.controller.Mode`
as the graph's controllers had it, and a
:class:`~pendulum_ros.core.simulator.SimulationResult` comparable field by field
with the reference simulator's (the tests do exactly that; the monitor node
prints it with the same words as ``pendulum-ros simulate``).

With an uncertain world (the plant's ``/pendulum/world`` settings, read with
:func:`~pendulum_ros.core.uncertainty.uncertainty_from_yaml`) a sample is keyed by
its stamp, the instant it describes, and counts at the tick it was delivered
(:func:`~pendulum_ros.core.uncertainty.delivery_due_ns`), as in the reference.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .controller import Firing, Mode
from .estimator import EstimatorSettings, PassageEstimator
from .feedback import FeedbackRegion
from .lockstep import tick_at_or_after
from .params import PendulumParams
from .sensing import Measurement
from .simulator import SimulationResult, summarise_run, Trajectory
from .uncertainty import delivery_due_ns, Uncertainty


@dataclass(frozen=True)
class FiredEvent:
    """A firing as the feedforward node announced it, with the sample that caused it."""

    sample_ns: int
    firing: Firing


def graph_modes(
    t_ns: np.ndarray,
    samples: dict[int, tuple[float, float]],
    fired: list[FiredEvent],
    region: FeedbackRegion,
    delivered: dict[int, int] | None = None,
    estimator: PassageEstimator | None = None,
) -> np.ndarray:
    """
    Per tick: FEEDBACK / COAST_IN_VIEW from the sample, else the announced burn's phase.

    A firing is in force out of view only if it came from the last visible sample
    (any later sample cancels or replaces it, as the trigger does). ``delivered``:
    {tick ns: stamp of the newest sample delivered then} (default: each sample at
    its stamp). ``estimator``: the feedback acted on this estimator's state (the
    filtered feedback, or carried to the tick: ``feedback_predict``), which is replayed
    over the samples in order.
    """
    by_sample = {event.sample_ns: event.firing for event in fired}
    if delivered is None:
        delivered = {t: t for t in samples}
    modes = np.empty(len(t_ns), dtype=np.int8)
    last_visible = None
    stamps = sorted(samples)
    replayed = 0
    for k, t in enumerate(int(v) for v in t_ns):
        if t in delivered:
            tick, t = t, delivered[t]
            theta, omega = samples[t]
            while estimator is not None and replayed < len(stamps) and stamps[replayed] <= t:
                stamp = stamps[replayed]
                burn = by_sample.get(estimator.estimate.t_ns) if estimator.estimate else None
                sample = Measurement(stamp, *samples[stamp])
                estimator.update(sample, burn, tick)  # acted on at its delivery tick
                theta, omega = estimator.feedback_state(sample)
                replayed += 1
            modes[k] = Mode.FEEDBACK if region.contains(theta, omega) else Mode.COAST_IN_VIEW
            last_visible = t
            continue
        firing = by_sample.get(last_visible)
        if firing is not None and firing.burns and firing.burn_start_ns <= t < firing.burn_end_ns:
            modes[k] = Mode.FEEDFORWARD_BURN
        elif firing is not None and firing.burns and t < firing.burn_start_ns:
            modes[k] = Mode.FEEDFORWARD_WAIT
        else:
            modes[k] = Mode.COAST_OUT_OF_VIEW
    return modes


def graph_result(
    params: PendulumParams,
    truth: list[tuple[int, float, float, float]],
    samples: dict[int, tuple[float, float]],
    fired: list[FiredEvent],
    final_state: tuple[float, float],
    origin_ns: int = 0,
    region: FeedbackRegion | None = None,
    uncertainty: Uncertainty | None = None,
    settings: EstimatorSettings | None = None,
) -> SimulationResult:
    """
    Rebuild the graph's run as a :class:`SimulationResult`.

    ``truth``: (stamp ns, theta rad unwrapped, theta' rad/s, torque N m) per tick,
    in tick order; ``samples``: {stamp ns: (theta, theta')}; ``final_state``: the
    plant's state after its last step (theta unwrapped); ``origin_ns``: ROS time of
    tick 0 (0 in lockstep), subtracted from every time; ``uncertainty``: the
    plant's world (None: the model), set on the result as ``simulate`` does;
    ``settings``: the controllers' estimator (None: the last-sample rule).
    """
    region = region or FeedbackRegion.for_params(params)
    estimator = None
    if settings is not None and (
        (settings.passage and settings.feedback_filter) or settings.feedback_predict
    ):
        estimator = PassageEstimator(params, settings, region)
    t_ns = np.array([row[0] - origin_ns for row in truth], dtype=np.int64)
    shifted = {t - origin_ns: state for t, state in samples.items()}
    delivered = delivery_ticks(sorted(shifted), uncertainty, params.control_period_ns)
    shifted_fired = [
        FiredEvent(e.sample_ns - origin_ns, _shift(e.firing, origin_ns)) for e in fired
    ]
    trajectory = Trajectory(
        t=t_ns * 1e-9,
        theta=np.array([row[1] for row in truth], dtype=float),
        omega=np.array([row[2] for row in truth], dtype=float),
        torque=np.array([row[3] for row in truth], dtype=float),
        mode=graph_modes(t_ns, shifted, shifted_fired, region, delivered, estimator),
        visible=np.array([int(t) in delivered for t in t_ns], dtype=bool),
    )
    duration = len(truth) * params.control_period
    result = summarise_run(
        trajectory, [e.firing for e in shifted_fired], final_state, duration, params, region
    )
    if uncertainty is not None and uncertainty.active:
        result.uncertainty = uncertainty
    return result


def delivery_ticks(
    stamps_ns: list[int], uncertainty: Uncertainty | None, dt_ns: int
) -> dict[int, int]:
    """Return {tick ns: stamp of the newest sample delivered at it} (stamps in order)."""
    if uncertainty is None or not uncertainty.active:
        return {t: t for t in stamps_ns}
    due = delivery_due_ns(stamps_ns, uncertainty, dt_ns)
    return {tick_at_or_after(d, dt_ns): stamp for stamp, d in zip(stamps_ns, due)}


def _shift(firing: Firing, origin_ns: int) -> Firing:
    if not origin_ns:
        return firing
    return replace(
        firing,
        crossing_time_ns=firing.crossing_time_ns - origin_ns,
        burn_start_ns=firing.burn_start_ns - origin_ns,
        burn_end_ns=firing.burn_end_ns - origin_ns,
    )
