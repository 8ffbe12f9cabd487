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
The catch-rate instrument: Monte Carlo trials of the whole closed loop.

A trial: the pendulum rests upright under feedback, a kick at t = 0 gives it a
random speed in [``kick_min``, ``kick_max``] rad/s in a random direction; it
leaves view, the protocol for its boundary speed fires, it comes back, and
feedback catches it -- or not. :func:`~pendulum_ros.core.trial_kernel.judge_tick`
decides each trial (caught, or why not) from the true state; the cost is the
paper's J = sum (Q e^2 + R u^2) dt from the kick to the decision, with the
controllers' torque.

Randomness: trial i's kick is row i of one draw from the seed's scenario stream
(``SeedSequence(seed, spawn_key=SCENARIO_KEY)``); its uncertain world uses the
streams ``SeedSequence(seed, spawn_key=(i, j))``. Every grid point reuses the
same seed, so the points differ only by the uncertainty (common random
numbers: smoother curves, honest differences).

:func:`batch_trials` runs many trials in the compiled kernel;
:func:`reference_trial` runs one through the reference simulator
(:func:`~pendulum_ros.core.simulator.simulate`) and judges its trajectory with
the same rules. Catch rates carry a 95 % Wilson interval.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

import numpy as np

from .dynamics import angle_from_upright, running_cost
from .estimator import EstimatorSettings
from .feedback import FeedbackRegion
from .params import PendulumParams
from .passage_kernel import estimator_constants, run_passage_trials
from .plant import Kick
from .protocols import ProtocolTable
from .simulator import CATCH_ANGLE_TOLERANCE, CATCH_RATE_TOLERANCE, simulate
from .trial_kernel import (
    C_DISTURBANCE_A,
    C_DISTURBANCE_B,
    C_TRUE_A,
    C_TRUE_INERTIA,
    CAUGHT,
    I_MAX_TICKS,
    JUDGE_CONSTANTS,
    judge_tick,
    LOOP_CONSTANTS,
    OUTCOMES,
    run_trials,
)
from .uncertainty import (
    BLOCK_TICKS,
    disturbance_coefficients,
    draw_block,
    stream_generator,
    STREAMS,
    ticks_of,
    true_model,
    Uncertainty,
)

SCENARIO_KEY = (2**32 - 1,)  # spawn key of the kicks' stream, apart from every trial's
WILSON_Z = 1.959963984540054  # two-sided 95 %


@dataclass(frozen=True)
class TrialScenario:
    """Kick range (rad/s) and the judge's deadlines (s) of a Monte Carlo trial."""

    kick_min: float = 1.0  # rad/s
    kick_max: float = 5.9  # rad/s (boundary speed 5.97, inside the shipped table)
    return_time: float = 4.0  # s out of view before a trial counts as not returned
    settle_time: float = 2.0  # s from the return (or the kick) to settle

    def __post_init__(self) -> None:
        if not (0.0 < self.kick_min <= self.kick_max < 50.0):
            raise ValueError(
                f'kick range must satisfy 0 < min <= max < 50 rad/s, got '
                f'[{self.kick_min}, {self.kick_max}]'
            )
        if not (self.return_time > 0.0 and self.settle_time > 0.0):
            raise ValueError('return_time and settle_time must be > 0 s')

    @property
    def duration(self) -> float:
        """Return the longest a trial can take before it is decided, s."""
        return 2.0 * self.settle_time + self.return_time


def trial_kicks(seed: int, trials: int, scenario: TrialScenario) -> np.ndarray:
    """Return the signed kicks (rad/s) of trials 0 .. trials - 1 for ``seed``."""
    generator = np.random.Generator(
        np.random.PCG64(np.random.SeedSequence(seed, spawn_key=SCENARIO_KEY))
    )
    draws = generator.random((trials, 2))
    speed = scenario.kick_min + (scenario.kick_max - scenario.kick_min) * draws[:, 0]
    return np.where(draws[:, 1] < 0.5, speed, -speed)


def judge_constants(params: PendulumParams, scenario: TrialScenario, region=None) -> np.ndarray:
    """Return the judge's constants (layout ``J_*`` of the kernel module)."""
    region = region or FeedbackRegion.for_params(params)
    dt = params.control_period
    return np.array(
        [
            params.visible_half_width,
            region.half_width,
            region.edge_speed,
            CATCH_ANGLE_TOLERANCE,
            CATCH_RATE_TOLERANCE,
            round(scenario.return_time / dt),
            round(scenario.settle_time / dt),
        ],
        dtype=float,
    )[:JUDGE_CONSTANTS]


def loop_constants(params: PendulumParams, uncertainty: Uncertainty, ticks: int):
    """Return the kernel's float and integer constants (layouts ``C_*``, ``I_*``)."""
    u = uncertainty
    c = np.zeros(LOOP_CONSTANTS)
    c[:C_DISTURBANCE_A] = [
        params.control_period,
        params.gravity_over_length,
        params.inertia,
        params.max_torque,
        params.feedback_gain_angle,
        params.feedback_gain_rate,
        u.sensor_noise_angle,
        u.sensor_noise_rate,
        u.sensor_noise_growth,
        u.sensor_jitter,
        u.sensor_dropout,
        u.actuator_gain,
        u.torque_noise,
        u.disturbance_torque,
    ]
    c[C_DISTURBANCE_A], c[C_DISTURBANCE_B] = disturbance_coefficients(u, params.control_period)
    c[C_TRUE_A:C_TRUE_INERTIA + 2] = true_model(params, u)
    c[C_TRUE_INERTIA + 2:] = [
        0.5 * params.inertia,
        params.mass * params.gravity * params.length,
        params.upright_energy,
        params.energy_weight,
        params.effort_weight,
    ]
    dt_ns = params.control_period_ns
    latency_ns = int(round(u.sensor_latency * 1e9))
    queue = (latency_ns + int(round(u.sensor_jitter * 1e9))) // dt_ns + 3
    ic = np.array(
        [dt_ns, latency_ns, ticks_of(u.actuator_delay, dt_ns), ticks, queue], dtype=np.int64
    )
    return c, ic


def table_arrays(table: ProtocolTable) -> tuple[np.ndarray, np.ndarray]:
    """Return the table as (v_min, v_max) rad/s rows and (t1, tau) integer-ns rows."""
    speeds = np.array([[row.v_min, row.v_max] for row in table], dtype=float).reshape(-1, 2)
    times = np.array(
        [[int(round(row.t1 * 1e9)), int(round(row.tau * 1e9))] for row in table], dtype=np.int64
    ).reshape(-1, 2)
    return speeds, times


@dataclass
class TrialOutcomes:
    """Per trial: outcome index into OUTCOMES, deciding tick, cost J up to it."""

    reason: np.ndarray
    decided_tick: np.ndarray
    cost: np.ndarray


def _draw_randoms(uncertainty, trial_indices, ticks):
    on = [name for name in STREAMS if uncertainty.stream_on(name)]
    stream_row = np.array([on.index(n) if n in on else -1 for n in STREAMS], dtype=np.int64)
    blocks = -(-ticks // BLOCK_TICKS) * BLOCK_TICKS
    randoms = np.empty((len(on), len(trial_indices), ticks if on else 0))
    for row, name in enumerate(on):
        for column, trial in enumerate(trial_indices):
            generator = stream_generator(uncertainty.seed, (int(trial),), name)
            randoms[row, column] = draw_block(generator, name, blocks)[:ticks]
    return randoms, stream_row


def batch_trials(
    params: PendulumParams,
    table: ProtocolTable,
    uncertainty: Uncertainty,
    scenario: TrialScenario,
    kicks: np.ndarray,
    first_trial: int = 0,
    chunk: int = 512,
    first_pass_ticks: int = 3 * BLOCK_TICKS,
    settings: EstimatorSettings | None = None,
) -> TrialOutcomes:
    """
    Run trials ``first_trial + j`` with signed kicks ``kicks[j]`` (rad/s) in the kernel.

    When random streams are on, every trial first gets ``first_pass_ticks``
    of random numbers; the few it does not decide in that time are run again
    from the start with the full horizon (same numbers, same result).
    ``settings`` (default: the last-sample rule) choose the controllers'
    estimator; the passage estimator runs in its own compiled kernel
    (:mod:`~pendulum_ros.core.passage_kernel`), the last-sample rule (and a
    passage estimator that believes the sensor noiseless, which is the same
    rule) in the trial kernel; ``feedback_predict`` (either rule) in the passage kernel.
    """
    passage = settings is not None and (
        settings.feedback_predict
        or (settings.passage and not (settings.noise_angle == 0.0 and settings.noise_rate == 0.0))
    )
    ec = estimator_constants(settings) if passage else None
    kicks = np.asarray(kicks, dtype=float)
    n = len(kicks)
    full = int(round(scenario.duration / params.control_period)) + 1
    jc = judge_constants(params, scenario)
    speeds, times = table_arrays(table)
    reason = np.full(n, -1, dtype=np.int64)
    decided = np.zeros(n, dtype=np.int64)
    cost = np.zeros(n)
    random = any(uncertainty.stream_on(name) for name in STREAMS)
    passes = (min(first_pass_ticks, full), full) if random else (full,)
    for ticks in passes:
        c, ic = loop_constants(params, uncertainty, ticks)
        todo = np.flatnonzero(reason < 0)
        for start in range(0, len(todo), chunk):
            part = todo[start:start + chunk]
            randoms, stream_row = _draw_randoms(uncertainty, part + first_trial, ticks)
            out = (
                np.empty(len(part), np.int64),
                np.empty(len(part), np.int64),
                np.empty(len(part)),
            )
            if passage:
                run_passage_trials(
                    kicks[part], randoms, stream_row, c, ic, jc, ec, speeds, times, *out
                )
            else:
                run_trials(kicks[part], randoms, stream_row, c, ic, jc, speeds, times, *out)
            reason[part], decided[part], cost[part] = out
        if ic[I_MAX_TICKS] == full:
            break
    return TrialOutcomes(reason, decided, cost)


def reference_trial(
    params: PendulumParams,
    table: ProtocolTable,
    uncertainty: Uncertainty,
    scenario: TrialScenario,
    kick: float,
    trial_index: int,
    settings: EstimatorSettings | None = None,
) -> tuple[int, int, float]:
    """Run trial ``trial_index`` in the reference simulator; return (outcome, tick, cost)."""
    result = simulate(
        params,
        table,
        (math.pi, 0.0),
        scenario.duration + params.control_period,
        [Kick(0.0, float(kick))],
        uncertainty=uncertainty,
        trial=(int(trial_index),),
        settings=settings,
    )
    trajectory = result.trajectory
    jc = judge_constants(params, scenario)
    state = np.zeros(3, dtype=np.int64)
    total = 0.0
    for k in range(len(trajectory)):
        theta, omega = float(trajectory.theta[k]), float(trajectory.omega[k])
        verdict = judge_tick(state, k, float(angle_from_upright(theta)), omega, jc)
        if verdict >= 0:
            return int(verdict), k, total
        step = running_cost(theta, omega, float(trajectory.torque[k]), params)
        total += float(step) * params.control_period
    return -1, len(trajectory), total


def instrument_settings(
    template: EstimatorSettings | None, uncertainty: Uncertainty
) -> EstimatorSettings | None:
    """
    Return ``template`` believing ``uncertainty``'s sensor noise (its datasheet); None: none.

    The instrument's estimator knows the sigmas and growth of the sensor it is
    given at each grid point, nothing else of the world.
    """
    if template is None or not template.passage:
        return template
    return replace(
        template,
        noise_angle=uncertainty.sensor_noise_angle,
        noise_rate=uncertainty.sensor_noise_rate,
        noise_growth=uncertainty.sensor_noise_growth,
    )


def wilson_interval(successes: int, trials: int, z: float = WILSON_Z) -> tuple[float, float]:
    """Return the Wilson score interval (low, high) of a binomial proportion."""
    if trials <= 0:
        return (0.0, 1.0)
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z / denominator * math.sqrt(p * (1.0 - p) / trials + z * z / (4 * trials * trials))
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarise_trials(outcomes: TrialOutcomes) -> dict:
    """Return trials, catch rate, its 95 % Wilson interval, mean caught cost, failure counts."""
    n = len(outcomes.reason)
    caught = outcomes.reason == CAUGHT
    low, high = wilson_interval(int(caught.sum()), n)
    return {
        'trials': n,
        'caught': int(caught.sum()),
        'catch_rate': float(caught.mean()) if n else 0.0,
        'catch_rate_low': low,
        'catch_rate_high': high,
        'mean_cost_caught': float(outcomes.cost[caught].mean()) if caught.any() else None,
        'outcomes': {name: int(np.sum(outcomes.reason == i)) for i, name in enumerate(OUTCOMES)},
        'undecided': int(np.sum(outcomes.reason < 0)),
    }
