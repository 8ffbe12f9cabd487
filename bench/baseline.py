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
The paper-style baseline: one scipy.integrate.odeint call per 1 ms step from Python.

Same dynamics, same 1 ms zero-order hold, same trip (boundary -> back in view),
same burn schedule (the trigger's integer-ns arithmetic) and same cost as
pendulum_ros.core.evaluate.evaluate_protocols, so its figures are comparable.
"""

import math

import numpy as np
from pendulum_ros.core.controller import boundary_state
from pendulum_ros.core.dynamics import running_cost
from pendulum_ros.core.evaluate import burn_schedule_ns
from pendulum_ros.core.feedback import FeedbackRegion
from pendulum_ros.core.sensing import is_visible
from scipy.integrate import odeint
from scipy.optimize import basinhopping


def _rhs(x, t, torque, a, inertia):
    return [x[1], a * math.sin(x[0]) + torque / inertia]


def odeint_trip(speed, t1, tau, params, horizon=6.0):
    """(cost J, caught) of one protocol, stepping odeint once per control period."""
    region = FeedbackRegion.for_params(params)
    start, end = (
        int(v[0])
        for v in burn_schedule_ns(np.array([speed]), np.array([t1]), np.array([tau]), params)
    )
    burn = -math.copysign(params.max_torque, speed)
    theta, omega = boundary_state(speed, params)
    dt, dt_ns = params.control_period, params.control_period_ns
    left, cost = False, 0.0
    for k in range(int(round(horizon / dt)) + 1):
        visible = bool(is_visible(theta, params))
        if left and visible:
            return cost, bool(region.contains(theta, omega))
        left |= not visible
        torque = burn if start <= k * dt_ns < end else 0.0
        cost += float(running_cost(theta, omega, torque, params)) * dt
        theta, omega = odeint(
            _rhs,
            [theta, omega],
            [0.0, dt],
            args=(torque, params.gravity_over_length, params.inertia),
        )[-1]
    return cost, False


def baseline_optimize(speed, params, seed, hops=5, maxfev=60, penalty=1e4, x0=(0.3, 0.2)):
    """Optimise as the paper does: Nelder-Mead inside basin hopping on the odeint cost."""
    calls = [0]

    def objective(x):
        calls[0] += 1
        t1, tau = float(x[0]), float(x[1])
        if t1 < 0 or tau < 0 or t1 > 1.2 or tau > 1.5:
            return penalty * 2
        cost, caught = odeint_trip(speed, t1, tau, params)
        return cost + (0.0 if caught else penalty)

    found = basinhopping(
        objective,
        x0,
        niter=hops,
        stepsize=0.05,
        T=10.0,
        rng=np.random.default_rng(seed),
        minimizer_kwargs={'method': 'Nelder-Mead', 'options': {'maxfev': maxfev}},
    )
    return float(found.x[0]), float(found.x[1]), float(found.fun), calls[0]
