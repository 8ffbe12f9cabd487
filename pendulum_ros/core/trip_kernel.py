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
The exact evaluation of protocols, compiled: the single-candidate fast path.

:func:`~pendulum_ros.core.evaluate.evaluate_protocols` advances all candidates
together with numpy; for one candidate its cost is numpy's per-call overhead
(about 30 array operations per 1 ms step, ~30 us), not arithmetic.
:func:`evaluate_protocols_compiled` runs the same trips -- same start on the
boundary, same trigger burn schedule, same give-up rule, same RK4, same cost
sum -- one compiled loop per candidate, and returns the same
:class:`~pendulum_ros.core.evaluate.ReturnOutcome` bit for bit, for any batch
size; :func:`evaluate_protocol` is its one-candidate form.
"""

from __future__ import annotations

import math

import numpy as np

from .controller import boundary_state
from .dynamics import energy_error
from .evaluate import burn_schedule_ns, protocol_arrays, ReturnOutcome
from .feedback import FeedbackRegion
from .params import PendulumParams
from .trial_kernel import njit, rk4_from, wrap


@njit(cache=True)
def _trips(theta0, omega0, burn_start, burn_end, burn_torque, steps, c, out_tick, out_state):
    # c: dt, dt_ns, window, a, inertia, half inertia, m g l, upright energy,
    #    edge energy error, Q, R. Per candidate: the tick it came back (-1:
    #    gave up or horizon), its cost and the state then (out_state columns).
    dt = c[0]
    dt_ns = int(c[1])
    window = c[2]
    for i in range(theta0.shape[0]):
        theta, omega = theta0[i], omega0[i]
        left_view = False
        trip_cost = 0.0
        out_tick[i] = -1
        for k in range(steps):
            t_ns = k * dt_ns
            visible = abs(wrap(theta) - math.pi) <= window
            sin_theta = math.sin(theta)
            cos_theta = math.cos(theta)
            error = (c[5] * omega**2 + c[6] * cos_theta) - c[7]
            if left_view and visible:
                out_tick[i] = k
                break
            if t_ns >= burn_end[i] and error < c[8]:
                break
            left_view = left_view or not visible
            torque = burn_torque[i] if burn_start[i] <= t_ns < burn_end[i] else 0.0
            trip_cost += (c[9] * error**2 + c[10] * torque**2) * dt
            theta, omega = rk4_from(theta, omega, sin_theta, torque, c[3], c[4], 0.0, dt)
        out_state[i, 0], out_state[i, 1], out_state[i, 2] = trip_cost, theta, omega


def evaluate_protocols_compiled(
    boundary_speed,
    t1,
    tau,
    params: PendulumParams,
    region: FeedbackRegion | None = None,
    horizon: float = 10.0,
) -> ReturnOutcome:
    """
    Evaluate every (theta'_0 rad/s, t1 s, tau s) exactly like ``evaluate_protocols``.

    Same arguments, broadcasting and checks; the same
    :class:`~pendulum_ros.core.evaluate.ReturnOutcome`, bit for bit.
    """
    region = region or FeedbackRegion.for_params(params)
    shape, speed, t1, tau = protocol_arrays(boundary_speed, t1, tau)
    start, end = burn_schedule_ns(speed, t1, tau, params)
    theta0 = np.pi + np.sign(speed) * (boundary_state(1.0, params)[0] - np.pi)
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
    torque = -np.sign(speed) * params.max_torque
    tick = np.empty(speed.size, dtype=np.int64)
    state = np.empty((speed.size, 3))
    _trips(theta0, speed.copy(), start, end, torque, steps, constants, tick, state)
    returned = tick >= 0
    return_time = np.where(returned, tick * params.control_period, np.nan)
    return_theta = np.where(returned, state[:, 1], np.nan)
    return_omega = np.where(returned, state[:, 2], np.nan)
    caught = returned & region.contains(np.nan_to_num(return_theta), np.nan_to_num(return_omega))
    return ReturnOutcome(
        returned=returned.reshape(shape),
        caught=caught.reshape(shape),
        cost=state[:, 0].reshape(shape),
        return_time=return_time.reshape(shape),
        return_theta=return_theta.reshape(shape),
        return_omega=return_omega.reshape(shape),
    )


def evaluate_protocol(
    boundary_speed: float,
    t1: float,
    tau: float,
    params: PendulumParams,
    region: FeedbackRegion | None = None,
    horizon: float = 10.0,
) -> ReturnOutcome:
    """Evaluate one protocol (0-d arrays), as ``evaluate_protocols`` would, bit for bit."""
    return evaluate_protocols_compiled(
        float(boundary_speed), float(t1), float(tau), params, region, horizon
    )
