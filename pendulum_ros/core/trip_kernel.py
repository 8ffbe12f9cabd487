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
The exact evaluation of one protocol, compiled: the single-candidate fast path.

:func:`~pendulum_ros.core.evaluate.evaluate_protocols` advances all candidates
together with numpy; for one candidate its cost is numpy's per-call overhead
(about 30 array operations per 1 ms step, ~30 us), not arithmetic.
:func:`evaluate_protocol` runs the same trip -- same start on the boundary,
same trigger burn schedule, same give-up rule, same RK4, same cost sum -- as
one compiled loop, and returns the same
:class:`~pendulum_ros.core.evaluate.ReturnOutcome` (0-d arrays) bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from .controller import boundary_state
from .dynamics import energy_error
from .evaluate import burn_schedule_ns, ReturnOutcome
from .feedback import FeedbackRegion
from .params import PendulumParams
from .trial_kernel import njit, rk4, wrap


@njit(cache=True)
def _trip(theta, omega, burn_start, burn_end, burn_torque, steps, c):
    # c: dt, dt_ns, window, a, inertia, half inertia, m g l, upright energy,
    #    edge energy error, Q, R
    dt = c[0]
    dt_ns = int(c[1])
    window = c[2]
    left_view = False
    trip_cost = 0.0
    for k in range(steps):
        t_ns = k * dt_ns
        visible = abs(wrap(theta) - math.pi) <= window
        error = (c[5] * omega**2 + c[6] * math.cos(theta)) - c[7]
        lost = t_ns >= burn_end and error < c[8]
        if (left_view and visible) or lost:
            return (left_view and visible), k, trip_cost, theta, omega
        left_view = left_view or not visible
        torque = burn_torque if burn_start <= t_ns < burn_end else 0.0
        trip_cost += (c[9] * error**2 + c[10] * torque**2) * dt
        theta, omega = rk4(theta, omega, torque, c[3], c[4], 0.0, dt)
    return False, -1, trip_cost, theta, omega


def evaluate_protocol(
    boundary_speed: float,
    t1: float,
    tau: float,
    params: PendulumParams,
    region: FeedbackRegion | None = None,
    horizon: float = 10.0,
) -> ReturnOutcome:
    """
    Evaluate one (theta'_0 rad/s, t1 s, tau s) exactly like ``evaluate_protocols``.

    Returns a :class:`~pendulum_ros.core.evaluate.ReturnOutcome` of 0-d arrays,
    equal bit for bit to ``evaluate_protocols(boundary_speed, t1, tau, ...)``.
    """
    speed, t1, tau = float(boundary_speed), float(t1), float(tau)
    if speed == 0.0 or not math.isfinite(speed):
        raise ValueError('boundary speeds must be finite and non-zero (rad/s)')
    if not (t1 >= 0.0 and tau >= 0.0 and math.isfinite(t1) and math.isfinite(tau)):
        raise ValueError('t1 and tau must be finite and >= 0 (s)')
    region = region or FeedbackRegion.for_params(params)
    start, end = (
        int(v[0])
        for v in burn_schedule_ns(np.array([speed]), np.array([t1]), np.array([tau]), params)
    )
    theta = float(np.pi + np.sign(speed) * (boundary_state(1.0, params)[0] - np.pi))
    constants = np.array(
        [
            params.control_period,
            params.control_period_ns,
            params.visible_half_width,
            params.gravity_over_length,
            params.inertia,
            0.5 * params.inertia,
            params.mass * params.gravity * params.length,
            params.upright_energy,
            float(energy_error(math.pi + params.visible_half_width, 0.0, params)),
            params.energy_weight,
            params.effort_weight,
        ]
    )
    steps = int(round(horizon / params.control_period)) + 1
    torque = float(-np.sign(speed) * params.max_torque)
    back, tick, cost, theta, omega = _trip(theta, speed, start, end, torque, steps, constants)
    nan = float('nan')
    return_time = tick * params.control_period if back else nan
    theta_back, omega_back = (theta, omega) if back else (nan, nan)
    caught = bool(back and region.contains(theta_back, omega_back))
    return ReturnOutcome(
        returned=np.array(bool(back)),
        caught=np.array(caught),
        cost=np.array(cost),
        return_time=np.array(return_time),
        return_theta=np.array(theta_back),
        return_omega=np.array(omega_back),
    )
