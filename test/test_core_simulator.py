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

"""The reference simulator reproduces the paper's facts, in both swing directions."""

import math

import numpy as np
from pendulum_ros.core.controller import boundary_state, Mode
from pendulum_ros.core.errors import PendulumError, StateError
from pendulum_ros.core.evaluate import evaluate_protocols
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table, make_table
from pendulum_ros.core.simulator import Kick, simulate, simulate_from_boundary
from pendulum_ros.paths import default_table_file
import pytest

PARAMS = PendulumParams()
NO_BURN = make_table([(0.0, 10.0, 0.0, 0.0)])


@pytest.mark.parametrize('speed', [0.5, 1.0, 1.5, 1.8, -0.5, -1.0, -1.5, -1.8])
def test_without_any_burn_every_speed_up_to_1_8_comes_back_into_the_feedback_region_and_is_caught(
    speed,
):
    result = simulate_from_boundary(PARAMS, NO_BURN, speed, duration=6.0)
    assert result.returns[0]['in_feedback_region']
    assert result.caught


@pytest.mark.parametrize('speed', [2.0, -2.0])
def test_without_any_burn_2_rad_s_is_not_caught(speed):
    result = simulate_from_boundary(PARAMS, NO_BURN, speed, duration=6.0)
    assert not result.returns[0]['in_feedback_region']
    assert not result.caught


def _catching_protocols(speed):
    t1, tau = np.meshgrid(np.arange(0.0, 1.2, 0.02), np.arange(0.0, 2.0, 0.02), indexing='ij')
    return evaluate_protocols(speed, t1, tau, PARAMS, horizon=3.0).caught.sum()


def test_above_about_6_2_rad_s_no_protocol_brings_the_pendulum_back_into_the_feedback_region():
    # Brute force over t1 in [0, 1.2) s and tau in [0, 2) s with the batch integrator.
    assert _catching_protocols(6.25) == 0
    assert _catching_protocols(-6.25) == 0
    assert _catching_protocols(6.0) > 0  # the search does find catches where physics allows


def test_the_shipped_table_catches_every_speed_on_a_0_05_grid_of_its_coverage_in_both_directions():
    table = load_table(default_table_file())
    low, high = table.coverage
    missed = []
    for speed in np.arange(max(low, 0.05), high + 1e-9, 0.05):
        for direction in (1, -1):
            result = simulate_from_boundary(PARAMS, table, direction * speed, duration=5.0)
            if not result.caught:
                missed.append(round(direction * speed, 3))
    assert missed == []


def test_a_mirrored_start_gives_the_mirrored_trajectory():
    table = load_table(default_table_file())
    right = simulate_from_boundary(PARAMS, table, 3.3, duration=4.0).trajectory
    left = simulate_from_boundary(PARAMS, table, -3.3, duration=4.0).trajectory
    assert np.allclose(left.theta - math.pi, -(right.theta - math.pi), atol=1e-9)
    assert np.allclose(left.omega, -right.omega, atol=1e-9)
    assert np.array_equal(left.torque == 0, right.torque == 0)
    assert np.allclose(left.torque, -right.torque, atol=1e-9)
    assert np.array_equal(left.mode, right.mode)


@pytest.mark.parametrize(
    'speed, t1, tau', [(3.1, 0.06, 0.36), (-4.2, 0.02, 0.48), (-4.2, 0.3, 0.3), (3.1, 0.3, 0.15)]
)
def test_the_batch_evaluator_and_the_simulator_agree_on_one_trip(speed, t1, tau):
    table = make_table([(0.0, 10.0, t1, tau)])
    result = simulate_from_boundary(PARAMS, table, speed, duration=3.0)
    outcome = evaluate_protocols(speed, t1, tau, PARAMS)
    back = result.returns[0]
    assert outcome.return_time == pytest.approx(back['t'], abs=1e-12)
    assert outcome.return_omega == pytest.approx(back['omega'], abs=1e-12)
    assert bool(outcome.caught) == back['in_feedback_region']


def test_the_fig4_scenario_kick_is_caught_after_one_revolution_with_one_burn():
    table = load_table(default_table_file())
    result = simulate(PARAMS, table, (math.pi, 0.0), 8.0, kicks=[Kick(0.5, 3.0)])
    assert result.caught and result.revolutions == 1 and result.excursions == 1
    (firing,) = result.firings
    assert firing.burns and firing.torque == -3.0
    burn = result.trajectory.torque[result.trajectory.mode == Mode.FEEDFORWARD_BURN]
    assert len(burn) == pytest.approx(firing.tau / PARAMS.control_period, abs=1) and np.all(
        burn == -3.0
    )
    assert result.catch_time > firing.burn_end_ns * 1e-9


def test_the_same_scenario_twice_gives_identical_trajectories():
    table = load_table(default_table_file())
    runs = [
        simulate(PARAMS, table, (math.pi, 0.0), 4.0, kicks=[Kick(0.2, -3.5)]).trajectory
        for _ in range(2)
    ]
    for name in ('t', 'theta', 'omega', 'torque', 'mode', 'visible'):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name))


def test_the_cost_is_the_integral_of_q_e_squared_plus_r_u_squared():
    result = simulate_from_boundary(PARAMS, NO_BURN, 1.0, duration=2.0)
    # Unforced until the catch, so up to then only Q e^2 with e constant.
    e = 0.5 * 1.0**2 - 10.0 * math.cos(boundary_state(1.0, PARAMS)[0]) - 10.0
    before_catch = result.trajectory.mode != Mode.FEEDBACK
    assert np.all(result.trajectory.torque[before_catch] == 0.0)
    assert result.cost >= e**2 * before_catch.sum() * 1e-3 * (1 - 1e-6)


def test_bad_states_and_durations_are_refused_with_a_clear_error():
    with pytest.raises(StateError, match="'theta' must be a finite number"):
        simulate(PARAMS, NO_BURN, (math.nan, 0.0), 1.0)
    with pytest.raises(StateError, match="'omega'"):
        simulate(PARAMS, NO_BURN, (0.0, math.inf), 1.0)
    with pytest.raises(PendulumError, match='duration'):
        simulate(PARAMS, NO_BURN, (math.pi, 0.0), -1.0)
    with pytest.raises(PendulumError, match='kick'):
        simulate(PARAMS, NO_BURN, (math.pi, 0.0), 1.0, kicks=[Kick(math.nan, 1.0)])
