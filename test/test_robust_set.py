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

"""Robust protocol sets: the fewest protocols and the widest margins (minimal-set objectives)."""

import itertools

import numpy as np
from pendulum_ros.cli import main
from pendulum_ros.core.catch_map import catch_map, CatchMap
from pendulum_ros.core.evaluate import evaluate_protocols
from pendulum_ros.core.minimal_set import build_minimal_set, candidate_pool, verify_table
from pendulum_ros.core.optimize import OptimizeSettings
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.robust_set import (
    fewest_rows,
    rows_to_table,
    table_margins,
    widest_margin_rows,
)
import pytest

PARAMS = PendulumParams()
STEP = 0.02  # rad/s, the map's grid in these tests
DELTA = 0.06  # rad/s, three grid steps
TIMING = 0.002  # s
V_MAX = 3.0  # rad/s


@pytest.fixture(scope='module')
def cmap():
    return catch_map(PARAMS, np.round(np.arange(1, 171) * STEP, 9), t1_max=0.4)


@pytest.fixture(scope='module')
def count_set(cmap):
    rows, reached = fewest_rows(cmap, DELTA, TIMING, V_MAX)
    assert reached
    return rows_to_table(rows, cmap.dt, 'test')


def caught_everywhere(table, delta, timing, step=0.01):
    """Numpy evaluator: each row's protocol at every speed of [v_min - d, v_max + d], t1 +-dt."""
    misses = []
    for p in table:
        speeds = np.arange(max(p.v_min - delta, step / 2), p.v_max + delta + 1e-9, step / 2)
        speeds = np.append(speeds, [p.v_max + delta])
        shifts = np.array([-timing, 0.0, timing]) if p.burns else np.zeros(1)
        v, s = np.meshgrid(speeds, shifts, indexing='ij')
        t1 = np.maximum(p.t1 + s, 0.0)
        for sign in (1.0, -1.0):
            out = evaluate_protocols(sign * v, t1, p.tau, PARAMS, horizon=4.0)
            misses += [(p.name, sign * float(x)) for x in speeds[~out.caught.all(axis=1)]]
    return misses


def test_count_set_is_caught_at_every_speed_within_delta_and_every_timing_shift(count_set):
    assert count_set.coverage == (0.0, V_MAX)
    assert count_set[0].tau == 0.0  # U0: no burn for the slowest speeds
    # The fine grid lies halfway between the map's points: the map never saw these speeds.
    assert caught_everywhere(count_set, DELTA, TIMING) == []


def test_count_set_is_caught_by_the_reference_simulator_at_its_switches(count_set):
    speeds = [0.05] + [p.v_max + d for p in count_set[:-1] for d in (-0.005, 0.0, 0.005)]
    check = verify_table(count_set, PARAMS, speeds + [V_MAX])
    assert check.all_caught, check.failures()


@pytest.fixture(scope='module')
def paper_set():
    """Build the paper's grouping with the same margin on the same range."""
    pool = candidate_pool(
        PARAMS, np.arange(1.9, 3.3, 0.1), margins=(0.0, 0.3), settings=OptimizeSettings(hops=2)
    )
    paper = build_minimal_set(pool, PARAMS, v_max=V_MAX, grid_step=STEP, speed_margin=DELTA)
    assert paper.target_reached
    return paper.table


def worst(table):
    return min(min(m) for m in table_margins(table, PARAMS, TIMING, step=0.01, reach=0.4))


def test_count_set_has_no_more_rows_than_the_paper_grouping_with_the_same_margin(
    count_set, paper_set
):
    assert len(count_set) <= len(paper_set)
    assert worst(count_set) >= DELTA - 1e-9


def test_margin_set_has_at_least_the_margin_of_the_cost_set_at_equal_count(cmap, paper_set):
    rows, built, top = widest_margin_rows(cmap, len(paper_set), TIMING, V_MAX)
    table = rows_to_table(rows, cmap.dt, 'test')
    assert len(table) <= len(paper_set) and table.coverage == (0.0, V_MAX)
    assert top == built  # 3 rad/s is far below the recoverable limit: no cap on top
    measured = worst(table)
    assert measured >= built - 1e-9
    assert measured >= worst(paper_set)


def test_min_t1_is_respected_and_the_set_still_catches(cmap):
    rows, reached = fewest_rows(cmap, DELTA, TIMING, V_MAX, min_t1=0.05)
    table = rows_to_table(rows, cmap.dt, 'test')
    assert reached and all(p.t1 >= 0.05 for p in table if p.burns)
    assert any(p.burns for p in table)
    assert caught_everywhere(table, DELTA, TIMING, step=0.04) == []


def _brute_force_count(caught, margin, v_max_index):
    """Return the fewest rows (row 0: column 0, no burn) covering 0..v_max_index, margin cells."""
    cells = range(caught.shape[0])
    for k in range(1, 5):
        for rest in itertools.product(cells, repeat=k - 1):
            order = (0, *rest)
            # Rows k: protocol order[k] on grid [a_k, b_k]; it must catch a_k - m .. b_k + m.
            for cuts in itertools.combinations(range(1, v_max_index + 1), k - 1):
                edges = [0, *cuts, v_max_index]
                ends = edges[1:]
                spans = [slice(max(a - margin, 0), b + margin + 1) for a, b in zip(edges, ends)]
                if all(caught[c, span].all() for c, span in zip(order, spans)):
                    return k
    return None


def test_the_greedy_cover_is_as_short_as_a_brute_force_search():
    rng = np.random.default_rng(3)
    compared = 0
    for _ in range(20):
        size, starts = 12, 3
        first = np.full((size, starts + 1), -1)
        last = np.full((size, starts + 1), -1)
        for s in range(1, starts + 1):  # a few random intervals of speeds per burn start
            for n in (1, 2):
                a = rng.integers(0, size - 2)
                b = min(a + rng.integers(3, 9), size - 1)
                run = slice(a, b + 1)
                first[run, s] = np.where(first[run, s] < 0, n, first[run, s])
                last[run, s] = np.maximum(last[run, s], n)
        free = np.arange(size) < rng.integers(2, 6)
        grid = np.arange(1, size + 1) * 0.1
        cmap = CatchMap(grid, first, last, free, 1e-3)
        v_max = float(grid[size - 3])
        rows, reached = fewest_rows(cmap, 0.1, 0.0, v_max)
        # Columns of the brute force: every (start, n) cell and no burn.
        cells = [free] + [
            (first[:, s] >= 0) & (first[:, s] <= n) & (n <= last[:, s])
            for s in range(1, starts + 1)
            for n in (1, 2)
        ]
        best = _brute_force_count(np.array(cells), 1, size - 3)
        if not free[0] or best is None:
            continue
        assert reached and len(rows) == best
        compared += 1
    assert compared >= 5


def test_output_is_a_protocol_table_usable_with_table(tmp_path, capsys):
    out = tmp_path / 'count.yaml'
    status = main(
        [
            'minimal-set',
            '--objective',
            'count',
            '--v-max',
            '2.4',
            '--grid-step',
            '0.05',
            '--speed-margin',
            '0.05',
            '--min-t1',
            '0.03',
            '--no-verify',
            '--out',
            str(out),
        ]
    )
    assert status == 0
    table = load_table(out)
    assert table.coverage == (0.0, 2.4)
    assert all(p.t1 >= 0.03 for p in table if p.burns)
    assert '--objective count' in table.source and '--min-t1 0.03' in table.source
    capsys.readouterr()
    assert main(['simulate', '--table', str(out), '--boundary-speed', '2.2', '--json']) == 0
    assert main(['minimal-set', '--measure', str(out), '--timing-margin', '0.002']) == 0
    assert 'worst margin' in capsys.readouterr().out


@pytest.mark.parametrize(
    'options',
    [
        ['--objective', 'margin', '--v-max', '3'],  # no --count
        ['--objective', 'margin', '--count', '0', '--v-max', '3'],
        ['--objective', 'count', '--count', '4'],
        ['--objective', 'count', '--timing-margin', '-0.001'],
        ['--objective', 'count', '--min-t1', '2'],
        ['--objective', 'best'],
        ['--objective', 'count', '--v-max', '9'],
    ],
)
def test_bad_objective_options_are_one_line_and_exit_2(tmp_path, capsys, options):
    out = tmp_path / 't.yaml'
    assert main(['minimal-set', *options, '--out', str(out)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()
