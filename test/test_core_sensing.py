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

"""Sensing: nothing outside the window, and the crossing time from the last sample."""

import math

from pendulum_ros.core.dynamics import rk4_step
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.sensing import is_visible, Measurement, observe, predicted_exit_time_ns
import pytest
from scipy.integrate import solve_ivp

PARAMS = PendulumParams()
W = PARAMS.visible_half_width


@pytest.mark.parametrize('offset', [0.0, 0.29, -0.29, W, -W])
def test_observe_returns_the_state_inside_the_window(offset):
    m = observe(5, math.pi + offset, 1.5, PARAMS)
    assert m is not None and m.t_ns == 5
    assert m.theta == pytest.approx(math.pi + offset) and m.omega == 1.5


@pytest.mark.parametrize('theta', [math.pi + 0.31, math.pi - 0.31, 0.0, 1.0, 5.0])
def test_observe_returns_nothing_outside_the_window(theta):
    assert observe(0, theta, 1.0, PARAMS) is None


def test_observation_wraps_the_angle_so_revolutions_do_not_hide_the_pendulum():
    m = observe(0, math.pi + 6 * math.pi + 0.1, 0.0, PARAMS)
    assert m is not None and m.theta == pytest.approx(math.pi + 0.1)
    assert is_visible(-math.pi, PARAMS)


def _true_crossing_time(theta0, omega0):
    edge = math.pi + math.copysign(W, omega0)

    def event(t, x):
        return x[0] - edge

    event.terminal = True
    solution = solve_ivp(
        lambda t, x: [x[1], -10.0 * math.sin(x[0])],
        (0, 2.0),
        [theta0, omega0],
        events=event,
        rtol=1e-12,
        atol=1e-12,
    )
    return solution.t_events[0][0]


@pytest.mark.parametrize('omega0', [0.97, 2.5, 6.0, -0.97, -2.5, -6.0])
def test_exactly_the_last_visible_sample_predicts_the_exit_and_its_crossing_time(omega0):
    # Coast from upright-ish toward the edge, sampling every control period.
    theta, omega = math.pi - math.copysign(0.1, omega0), omega0
    t_ns, predictions = 0, []
    start = (theta, omega)
    while is_visible(theta, PARAMS):
        predictions.append(predicted_exit_time_ns(Measurement(t_ns, theta, omega), PARAMS))
        theta, omega = rk4_step(theta, omega, 0.0, PARAMS)
        t_ns += PARAMS.control_period_ns
    assert all(p is None for p in predictions[:-1])
    assert predictions[-1] is not None
    crossing = predictions[-1] * 1e-9
    assert crossing == pytest.approx(_true_crossing_time(*start), abs=1e-8)
    assert (t_ns - PARAMS.control_period_ns) * 1e-9 <= crossing <= t_ns * 1e-9


def test_a_sample_moving_back_toward_upright_predicts_no_exit():
    assert predicted_exit_time_ns(Measurement(0, math.pi + 0.2999, -1.0), PARAMS) is None
    assert predicted_exit_time_ns(Measurement(0, math.pi - 0.2999, 1.0), PARAMS) is None
