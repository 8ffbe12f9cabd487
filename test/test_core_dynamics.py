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

"""Physics: energy conservation, the homoclinic orbit, RK4 order, batch = scalar."""

import math

import numpy as np
from pendulum_ros.core.dynamics import (
    angle_from_upright,
    energy,
    energy_error,
    homoclinic_speed,
    rk4_step,
    rollout,
    saturate,
)
from pendulum_ros.core.params import PendulumParams
import pytest
from scipy.integrate import solve_ivp

PARAMS = PendulumParams()


@pytest.mark.parametrize(
    'theta0, omega0', [(0.3, 0.0), (math.pi - 0.3, 1.2), (math.pi + 0.3, 5.0), (1.0, -3.0)]
)
def test_unforced_energy_drift_over_10_s_of_rk4_at_1_ms_is_below_1e_6_relative(theta0, omega0):
    e0 = energy(theta0, omega0, PARAMS)
    thetas, omegas = rollout(theta0, omega0, np.zeros(10_000), PARAMS)
    drift = np.max(np.abs(energy(thetas, omegas, PARAMS) - e0))
    assert drift / abs(e0) < 1e-6


def test_homoclinic_speed_at_the_window_edge_matches_its_closed_form():
    # 1/2 v^2 = (-g/l)(1 - cos w) at theta = pi -+ w: an independent closed form.
    w = PARAMS.visible_half_width
    expected = math.sqrt(2 * 10.0 * (1 - math.cos(w)))
    assert homoclinic_speed(math.pi - w, PARAMS) == pytest.approx(expected, rel=1e-12)
    assert homoclinic_speed(math.pi + w, PARAMS) == pytest.approx(0.9452, abs=1e-4)
    # ... and it lies on the upright energy level.
    assert energy_error(math.pi - w, expected, PARAMS) == pytest.approx(0.0, abs=1e-12)


def test_upright_energy_is_10_joules_for_the_paper_parameters():
    assert energy(math.pi, 0.0, PARAMS) == pytest.approx(10.0)
    assert PARAMS.upright_energy == pytest.approx(10.0)


def test_rk4_is_fourth_order_against_a_tight_reference_solution():
    theta0, omega0, torque, duration = 2.0, 1.5, 1.0, 1.0
    reference = solve_ivp(
        lambda t, x: [x[1], -10.0 * math.sin(x[0]) + torque],
        (0, duration),
        [theta0, omega0],
        rtol=1e-13,
        atol=1e-13,
        method='DOP853',
    ).y[:, -1]
    errors = []
    for dt in (0.02, 0.01):
        theta, omega = theta0, omega0
        for _ in range(int(round(duration / dt))):
            theta, omega = rk4_step(theta, omega, torque, PARAMS, dt)
        errors.append(math.hypot(theta - reference[0], omega - reference[1]))
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.15)


def test_a_batch_step_equals_the_same_steps_taken_one_by_one():
    rng = np.random.default_rng(7)
    theta = rng.uniform(0, 2 * np.pi, 50)
    omega = rng.uniform(-6, 6, 50)
    torque = rng.choice([-3.0, 0.0, 3.0], 50)
    batch_theta, batch_omega = rk4_step(theta, omega, torque, PARAMS)
    for i in range(50):
        single = rk4_step(float(theta[i]), float(omega[i]), float(torque[i]), PARAMS)
        assert single[0] == pytest.approx(batch_theta[i], abs=1e-14)
        assert single[1] == pytest.approx(batch_omega[i], abs=1e-14)


def test_upright_is_unstable_with_the_rate_sqrt_of_minus_g_over_l():
    # A tiny offset grows like exp(sqrt(10) t) near upright.
    offset = 1e-8
    thetas, _ = rollout(math.pi + offset, 0.0, np.zeros(1000), PARAMS)
    growth = angle_from_upright(thetas[-1]) / offset
    assert growth == pytest.approx(math.cosh(math.sqrt(10.0) * 1.0), rel=1e-4)


def test_torque_is_saturated_at_the_actuator_limit():
    assert saturate(10.0, PARAMS) == 3.0
    assert saturate(-10.0, PARAMS) == -3.0
    assert saturate(1.25, PARAMS) == 1.25
