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

"""Offline optimisation of (t1, tau): the paper's Fig. 3b facts, on reduced sweeps."""

import math

import numpy as np
from pendulum_ros.cli import main
from pendulum_ros.core.cost_map import cost_maps
from pendulum_ros.core.dynamics import energy, rk4_step
from pendulum_ros.core.energy_budget import catch_energy_band
from pendulum_ros.core.evaluate import evaluate_protocols
from pendulum_ros.core.feedback import FeedbackRegion
from pendulum_ros.core.optimize import optimize_speeds, OptimizeSettings
from pendulum_ros.core.optimum_file import load_result, ResultFileError, save_result
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.sensing import is_visible
import pytest

PARAMS = PendulumParams()
FAST = OptimizeSettings(hops=4)


@pytest.fixture(scope='module')
def sweep():
    return optimize_speeds(np.linspace(0.5, 5.0, 10), PARAMS, FAST, seed=0)


def test_no_burn_region_ends_between_1_8_and_2_rad_s():
    result = optimize_speeds([1.7, 1.8, 2.0, 2.2], PARAMS, FAST)
    taus = result.column('tau')
    assert list(taus[:2]) == [0.0, 0.0]
    assert np.all(taus[2:] > 0)
    assert result.column('caught').all()


def test_t1_falls_and_tau_grows_with_boundary_speed(sweep):
    burning = [r for r in sweep.rows if r.tau > 0]
    assert len(burning) >= 6
    assert np.all(np.diff([r.tau for r in burning]) > 0)
    assert np.all(np.diff([r.t1 for r in burning if r.speed >= 2.5]) < 0)


def test_every_speed_of_the_papers_range_is_caught(sweep):
    assert sweep.column('caught').all()


def test_reported_cost_is_the_exact_evaluators(sweep):
    speeds, t1, tau = (sweep.column(c) for c in ('speed', 't1', 'tau'))
    exact = evaluate_protocols(speeds, t1, tau, PARAMS, horizon=6.0)
    np.testing.assert_array_equal(exact.cost, sweep.column('cost'))
    np.testing.assert_array_equal(exact.caught, sweep.column('caught'))


def test_cost_map_before_the_coast_matches_the_evaluator_to_rounding():
    (cost_map,) = cost_maps([4.0], PARAMS, FAST)
    k_on, n = cost_map.best_cell()
    t1, tau = cost_map.protocol_of_cell(k_on, n)
    assert cost_map.cell(t1, tau) == (k_on, n)
    exact = evaluate_protocols(4.0, t1, tau, PARAMS)
    # The surrogate differs only in the coast after the burn (time of flight by table).
    assert exact.caught
    assert cost_map.value_of_cell(k_on, n) == pytest.approx(float(exact.cost), abs=0.5)


def test_no_catch_above_the_physical_limit_of_6_1_rad_s():
    result = optimize_speeds([6.1, 6.2], PARAMS, OptimizeSettings(hops=2, tau_max=2.0))
    assert list(result.column('caught')) == [True, False]


def test_catch_band_is_the_return_energies_of_the_feedback_region():
    low, high = catch_energy_band(PARAMS, FeedbackRegion.for_params(PARAMS))
    assert low == pytest.approx(10 * math.cos(0.3))
    assert high == pytest.approx(10 * math.cos(0.3) + 0.5 * 1.88**2, abs=0.02)


def _first_sample_caught(total_energy: float, phase: float) -> bool:
    """Coast into view toward upright with ``total_energy`` J; tell if its first sample is in."""
    region = FeedbackRegion.for_params(PARAMS)

    def speed(theta):
        return math.sqrt(2.0 * (total_energy - float(energy(theta, 0.0, PARAMS))) / PARAMS.inertia)

    edge = math.pi - region.half_width - 1e-9  # just out of view
    theta = edge - phase * speed(edge) * PARAMS.control_period  # phase of the sample grid
    omega = speed(theta)
    while not is_visible(theta, PARAMS):
        theta, omega = rk4_step(theta, omega, 0.0, PARAMS)
    return bool(region.contains(theta, omega))


def test_the_catch_band_allows_for_the_first_sample_lying_up_to_a_step_inside_the_edge():
    region = FeedbackRegion.for_params(PARAMS)
    top = catch_energy_band(PARAMS, region)[1]
    top_at_edge = catch_energy_band(PARAMS, region, on_sample_grid=False)[1]
    assert top_at_edge - top == pytest.approx(0.011, abs=5e-4)  # J
    phases = np.linspace(0.0, 1.0, 50, endpoint=False)
    # At the top of the band at the edge itself, the first sample is always past the
    # region's slanted edge; at the top of the band on the sample grid, it never is.
    assert not any(_first_sample_caught(top_at_edge - 1e-9, p) for p in phases)
    assert all(_first_sample_caught(top - 1e-9, p) for p in phases)


def test_same_seed_gives_identical_results():
    a = optimize_speeds([3.0, 4.0], PARAMS, FAST, seed=7)
    b = optimize_speeds([3.0, 4.0], PARAMS, FAST, seed=7)
    assert a.to_csv() == b.to_csv()


def test_result_file_round_trips(tmp_path, sweep):
    path = tmp_path / 'sweep.csv'
    save_result(sweep, path)
    rows = load_result(path)
    assert [r[:3] for r in rows] == [(r.speed, r.t1, r.tau) for r in sweep.rows]


@pytest.mark.parametrize(
    'text',
    [
        '',
        'a,b\n1,2\n',
        'theta_dot0,t1,tau,cost,caught\n1,2,x,4,1\n',
        'theta_dot0,t1,tau,cost,caught\n1,nan,0,4,1\n',
    ],
)
def test_malformed_result_file_is_refused(tmp_path, text):
    path = tmp_path / 'bad.csv'
    path.write_text(text)
    with pytest.raises(ResultFileError):
        load_result(path)


@pytest.mark.parametrize(
    'argv',
    [
        ['optimize', '--v-min', '3', '--v-max', '2'],
        ['optimize', '--count', '0'],
        ['optimize', '--v-max', 'inf'],
        ['optimize', '--hops', 'nan'],
        ['optimize', '--out', '/nonexistent-folder/x.csv'],
    ],
)
def test_bad_optimize_input_is_one_line_and_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'error' in err


def test_optimize_cli_writes_table_and_json(tmp_path, capsys):
    out = tmp_path / 'sweep.csv'
    assert (
        main(
            [
                'optimize',
                '--v-min',
                '2.5',
                '--v-max',
                '3',
                '--count',
                '2',
                '--hops',
                '2',
                '--out',
                str(out),
                '--json',
            ]
        )
        == 0
    )
    import json

    summary = json.loads(capsys.readouterr().out)
    assert summary['count'] == 2 and summary['caught'] == 2
    assert len(load_result(out)) == 2
    assert not [p for p in tmp_path.iterdir() if p.name.startswith('.')]
