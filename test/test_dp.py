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

"""DP benchmark: bang-bang, symmetric, and both Fig. 1 starts reach the feedback region."""

import numpy as np
from pendulum_ros.core.dp import (
    DPSettings,
    FIG1_STARTS,
    load_npz,
    mirror,
    save_npz,
    simulate_policy,
    solve,
)
from pendulum_ros.core.dynamics import energy_error
from pendulum_ros.core.errors import PendulumError
from pendulum_ros.core.params import PendulumParams
import pytest

PARAMS = PendulumParams()


@pytest.fixture(scope='module')
def dp():
    return solve(PARAMS, DPSettings(n_theta=81, n_omega=81))


def test_value_iteration_converges(dp):
    assert dp.residual < 1e-4
    assert np.all(dp.value >= 0)


def test_policy_is_bang_bang(dp):
    assert set(np.unique(dp.policy)) == {-3.0, 0.0, 3.0}


def test_policy_is_odd_under_the_mirror_symmetry(dp):
    odd = dp.policy == -mirror(dp.policy)
    # Only the nodes the mirror maps onto themselves (the bottom at rest) may differ:
    # there u must be 0 for symmetry, but pushing either way is optimal.
    fixed = np.zeros_like(odd)
    fixed[0, (dp.omega.size - 1) // 2] = True
    assert np.all(odd | fixed)


def test_policy_pumps_at_low_energy_and_bleeds_at_high_energy(dp):
    theta, omega = np.meshgrid(dp.theta, dp.omega, indexing='ij')
    e = energy_error(theta, omega, PARAMS)
    near_bottom = (np.cos(theta) > 0.9) & (omega != 0)  # at rest the push has no sign to check
    power = dp.policy * omega
    assert np.all(power[near_bottom & (e < -5) & (dp.policy != 0)] > 0)
    assert np.all(power[near_bottom & (e > 5) & (dp.policy != 0)] < 0)
    assert np.mean(dp.policy[near_bottom & (np.abs(e) > 5)] != 0) > 0.5


@pytest.mark.parametrize('name', sorted(FIG1_STARTS))
def test_both_fig1_starts_reach_the_feedback_region_and_are_caught(dp, name):
    run = simulate_policy(dp, PARAMS, FIG1_STARTS[name], duration=25.0)
    assert run.entered_region_at is not None
    assert run.caught


def test_low_energy_start_is_pumped_over_several_swings(dp):
    run = simulate_policy(dp, PARAMS, FIG1_STARTS['low_energy'], duration=25.0)
    assert run.summary()['swings'] >= 3


def test_npz_round_trip_and_bad_file(dp, tmp_path):
    path = tmp_path / 'dp.npz'
    save_npz(dp, path)
    loaded = load_npz(path)
    np.testing.assert_array_equal(loaded.policy, dp.policy)
    np.testing.assert_array_equal(loaded.value, dp.value)
    assert loaded.params == PARAMS
    (tmp_path / 'bad.npz').write_text('not an npz')
    with pytest.raises(PendulumError):
        load_npz(tmp_path / 'bad.npz')
