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
Batch evaluation of feedforward protocols over one trip out of view.

For arrays of (theta'_0, t1, tau) -- broadcast together -- every trajectory
starts on the decision boundary (:func:`~pendulum_ros.core.controller.boundary_state`),
burns -u_max sign(theta'_0) on the trigger's own schedule (the same
:class:`~pendulum_ros.core.controller.FeedforwardTrigger` arithmetic: crossing
time estimated from the first sample, burn switching in integer ns) and
coasts until it is visible again. The outcome says whether that return lands
in the feedback region (the catch) and what the paper's running cost was on
the way. All trajectories advance together in one numpy RK4 loop, which is
what makes the offline optimisation fast.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from .controller import boundary_state, FeedforwardTrigger
from .dynamics import energy_error, rk4_step, running_cost
from .feedback import FeedbackRegion
from .params import PendulumParams
from .protocols import make_table
from .sensing import is_visible, Measurement


@dataclass(frozen=True)
class ReturnOutcome:
    """
    Per candidate (arrays of the broadcast input shape).

    ``returned``: came back into view within the horizon; ``caught``: came
    back inside the feedback region; ``cost``: sum of (Q e^2 + R u^2) dt from
    the crossing to the return (or the horizon), J; ``return_time``: s after
    the start (NaN if never); ``return_theta``/``return_omega``: the first
    visible state after the trip (rad, rad/s; NaN if never).
    """

    returned: np.ndarray
    caught: np.ndarray
    cost: np.ndarray
    return_time: np.ndarray
    return_theta: np.ndarray
    return_omega: np.ndarray


def burn_schedule_ns(
    boundary_speed: np.ndarray, t1: np.ndarray, tau: np.ndarray, params: PendulumParams
):
    """Burn start and end (integer ns after the first sample) as the trigger computes them."""
    crossing = {}
    for speed in np.unique(boundary_speed):
        theta, omega = boundary_state(float(speed), params)
        trigger = FeedforwardTrigger(params, make_table([]))
        crossing[float(speed)] = trigger.on_sample(
            Measurement(0, theta, omega)
        ).fired.crossing_time_ns
    crossing_ns = np.vectorize(lambda v: crossing[float(v)], otypes=[np.int64])(boundary_speed)
    start = crossing_ns + np.rint(t1 * 1e9).astype(np.int64)
    end = start + np.rint(tau * 1e9).astype(np.int64)
    return start, end


def protocol_arrays(
    boundary_speed, t1, tau
) -> tuple[tuple[int, ...], np.ndarray, np.ndarray, np.ndarray]:
    """
    Return (shape, speeds, t1s, taus): the arguments broadcast together, then flat.

    The input check of the exact evaluators: ValueError unless every boundary
    speed is finite and non-zero (rad/s) and every t1 and tau finite and >= 0 (s).
    """
    speed, t1, tau = np.broadcast_arrays(
        np.asarray(boundary_speed, dtype=float),
        np.asarray(t1, dtype=float),
        np.asarray(tau, dtype=float),
    )
    shape = speed.shape
    speed, t1, tau = speed.ravel(), t1.ravel(), tau.ravel()
    if np.any(speed == 0) or not np.all(np.isfinite(speed)):
        raise ValueError('boundary speeds must be finite and non-zero (rad/s)')
    if np.any(t1 < 0) or np.any(tau < 0) or not np.all(np.isfinite(t1) & np.isfinite(tau)):
        raise ValueError('t1 and tau must be finite and >= 0 (s)')
    return shape, speed, t1, tau


def evaluate_protocols(
    boundary_speed,
    t1,
    tau,
    params: PendulumParams,
    region: FeedbackRegion | None = None,
    horizon: float = 10.0,
) -> ReturnOutcome:
    """
    Simulate every (theta'_0, t1, tau) combination for one trip out of view.

    Parameters
    ----------
    boundary_speed : array_like
        theta'_0 at the decision boundary, rad/s, non-zero; its sign is the
        swing direction.
    t1, tau : array_like
        Burn delay after the crossing and burn duration, s, >= 0.
    params : PendulumParams
        The model.
    region : FeedbackRegion, optional
        The region a return must land in; the paper's for ``params`` by default.
    horizon : float
        Give up after this many seconds (the trajectory never returned).

    """
    region = region or FeedbackRegion.for_params(params)
    shape, speed, t1, tau = protocol_arrays(boundary_speed, t1, tau)

    burn_start, burn_end = burn_schedule_ns(speed, t1, tau, params)
    burn_torque = -np.sign(speed) * params.max_torque
    theta = np.pi + np.sign(speed) * (boundary_state(1.0, params)[0] - np.pi)
    omega = speed.copy()

    n = speed.size
    cost = np.zeros(n)
    return_time = np.full(n, np.nan)
    return_theta = np.full(n, np.nan)
    return_omega = np.full(n, np.nan)
    dt_ns = params.control_period_ns
    dt = params.control_period
    # Below the energy of resting at the window edge a coasting pendulum can never be
    # seen again: such candidates are settled (not returned) as soon as their burn ends.
    edge_energy = float(energy_error(math.pi + params.visible_half_width, 0.0, params))
    # Only candidates still on their trip are integrated: `index` maps the working
    # arrays back to the candidates, and they shrink as candidates finish.
    index = np.arange(n)
    left_view = np.zeros(n, dtype=bool)
    trip_cost = np.zeros(n)
    for k in range(int(round(horizon / dt)) + 1):
        t_ns = k * dt_ns
        visible = is_visible(theta, params)
        back = left_view & visible
        lost = (t_ns >= burn_end) & (energy_error(theta, omega, params) < edge_energy)
        done = back | lost
        if done.any():
            finished = index[done]
            cost[finished] = trip_cost[done]
            returned_now = index[back]
            return_time[returned_now] = k * dt
            return_theta[returned_now] = theta[back]
            return_omega[returned_now] = omega[back]
            keep = ~done
            index, theta, omega, visible, left_view, trip_cost = (
                index[keep],
                theta[keep],
                omega[keep],
                visible[keep],
                left_view[keep],
                trip_cost[keep],
            )
            burn_start, burn_end, burn_torque = burn_start[keep], burn_end[keep], burn_torque[keep]
            if not index.size:
                break
        left_view |= ~visible
        torque = np.where((burn_start <= t_ns) & (t_ns < burn_end), burn_torque, 0.0)
        trip_cost += running_cost(theta, omega, torque, params) * dt
        theta, omega = rk4_step(theta, omega, torque, params)
    cost[index] = trip_cost  # still out (and out of energy to give up on) at the horizon

    returned = ~np.isnan(return_time)
    caught = returned & region.contains(np.nan_to_num(return_theta), np.nan_to_num(return_omega))
    return ReturnOutcome(
        returned=returned.reshape(shape),
        caught=caught.reshape(shape),
        cost=cost.reshape(shape),
        return_time=return_time.reshape(shape),
        return_theta=return_theta.reshape(shape),
        return_omega=return_omega.reshape(shape),
    )
