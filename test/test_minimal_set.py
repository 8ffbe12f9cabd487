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

"""The minimal protocol set: the paper's greedy grouping, checked in both directions."""

import numpy as np
from pendulum_ros.cli import main
from pendulum_ros.core.minimal_set import (
    build_minimal_set,
    candidate_pool,
    greedy_cover,
    verification_speeds,
    verify_table,
)
from pendulum_ros.core.optimize import OptimizeSettings
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table
from pendulum_ros.paths import default_table_file
import pytest

PARAMS = PendulumParams()


@pytest.fixture(scope='module')
def set_0_to_5():
    pool = candidate_pool(
        PARAMS, np.arange(1.9, 5.3, 0.1), margins=(0.0, 0.3), settings=OptimizeSettings(hops=2)
    )
    return build_minimal_set(pool, PARAMS, v_max=5.0, grid_step=0.02, speed_margin=0.04)


def test_minimal_set_for_0_to_5_has_about_six_protocols(set_0_to_5):
    assert set_0_to_5.target_reached
    assert set_0_to_5.covered == (0.0, 5.0)
    assert 5 <= len(set_0_to_5.table) <= 9
    assert set_0_to_5.table[0].tau == 0.0  # U0: no burn


def test_protocols_start_earlier_and_burn_longer_as_speed_grows(set_0_to_5):
    burning = [p for p in set_0_to_5.table if p.burns]
    assert np.all(np.diff([p.tau for p in burning]) > 0)
    assert np.all(np.diff([p.t1 for p in burning]) <= 0)


def test_minimal_set_catches_a_fine_grid_in_both_directions_in_the_reference_simulator(set_0_to_5):
    speeds = verification_speeds(set_0_to_5.table, 0.1)
    check = verify_table(set_0_to_5.table, PARAMS, speeds)
    assert check.all_caught, check.failures()
    assert check.speeds.min() < 0.1 and check.speeds.max() == 5.0


def test_greedy_takes_the_candidate_reaching_furthest_and_keeps_margins():
    grid = np.arange(1, 21) * 0.1
    caught = np.zeros((3, 20), dtype=bool)
    caught[0, :8] = True  # covers up to 0.8
    caught[1, 5:15] = True  # 0.6..1.5
    caught[2, 6:20] = True  # 0.7..2.0, reaches furthest but does not catch 0.6
    rows, reached = greedy_cover(grid, caught, margin_cells=1, v_max=1.9)
    assert reached
    assert [r[0] for r in rows] == [0, 2]
    # Row 0 ends (exclusive) at 0.8, its last caught speed, so the next
    # protocol takes over where both still catch; it stops one cell short of 2.0.
    assert rows[0][2] == pytest.approx(0.8)
    assert rows[1][2] == pytest.approx(1.9)  # clipped at the requested v_max


def test_shipped_table_is_a_verified_minimal_set():
    table = load_table(default_table_file())
    assert 'pendulum-ros minimal-set' in table.source
    assert table.coverage[0] == 0.0 and table.coverage[1] >= 5.0
    speeds = np.array([0.3, 1.7, 2.3, 3.1, 4.2, 4.9, table.coverage[1] - 0.01])
    check = verify_table(table, PARAMS, speeds)
    assert check.all_caught, check.failures()


def test_bad_minimal_set_input_is_one_line_and_nothing_written(tmp_path, capsys):
    bad = tmp_path / 'bad.csv'
    bad.write_text('theta_dot0,t1,tau,cost,caught\n1.0,0.1\n')
    out = tmp_path / 'table.yaml'
    assert main(['minimal-set', '--input', str(bad), '--out', str(out)]) == 2
    assert main(['minimal-set', '--input', str(tmp_path / 'missing.csv'), '--out', str(out)]) == 2
    assert main(['minimal-set', '--input', str(bad), '--out', '/nonexistent-folder/t.yaml']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3
    assert list(tmp_path.iterdir()) == [bad]
