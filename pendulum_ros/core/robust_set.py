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
Protocol sets chosen for robustness: the fewest protocols, or the widest margins.

A row (v_min, v_max, t1, tau) is *robust* with speed margin delta (rad/s) and
timing margin dt_m (s) when its protocol catches every speed of
[v_min - delta, v_max + delta], in both swing directions, with its burn moved by
any crossing-time error in [-dt_m, +dt_m]. Among all 1 ms burn cells
(:mod:`.catch_map`) this is an interval-cover problem:

* :func:`fewest_rows` (``--objective count``): from the covered speed so far,
  take the cell whose robust run of speeds reaches furthest (the classic greedy
  interval cover, which is optimal: no set of fewer robust rows exists among the
  tabulated cells);
* :func:`widest_margin_rows` (``--objective margin``): the largest speed margin
  at which ``count`` rows still cover the range (bisection on the margin over
  :func:`fewest_rows`).

The switch between two rows is then set in the middle of their protocols'
overlap, so both sides keep at least the margin. The burn length n of a cell is
the middle of the lengths that catch the whole row, which keeps the landing
energy away from the catch band's edges. :func:`table_margins` measures any table's
margins with the exact evaluator, independently of the map.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from .catch_map import catch_map, CatchMap, protocol_of_cell
from .errors import PendulumError
from .params import PendulumParams
from .progress import Progress, silent
from .protocols import make_table, ProtocolTable
from .trip_kernel import evaluate_protocols_compiled


@dataclass(frozen=True)
class RobustRow:
    """A row of a robust set: burn cell (start, steps) (steps 0 = no burn), speeds in rad/s."""

    start: int
    steps: int
    v_min: float
    v_max: float
    run: tuple[float, float]  # rad/s, the grid speeds the cell catches robustly around the row


def timing_window(cmap: CatchMap, cells: int) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (low, high) burn lengths that catch each speed from each start within +-``cells``.

    ``low[j, s] > high[j, s]`` where none does. A shift before step 0 is clipped to
    step 0 (t1 clipped at 0 starts the burn at the crossing, which is step 0 or 1 after
    the boundary sample), so every start from 0 up must catch then.
    """
    big = np.iinfo(np.int64).max // 2
    first = np.where(cmap.first >= 0, cmap.first, big)
    last = np.where(cmap.first >= 0, cmap.last, -1)
    starts = cmap.starts
    low = np.full(first.shape, big)
    high = np.full(first.shape, -1)
    usable = slice(1, starts - cells + 1)
    low[:, usable] = 0
    high[:, usable] = big
    for shift in range(-cells, cells + 1):
        index = np.clip(np.arange(1, starts - cells + 1) + shift, 0, starts)
        low[:, usable] = np.maximum(low[:, usable], first[:, index])
        high[:, usable] = np.minimum(high[:, usable], last[:, index])
    return low, high


def _best_from(low, high, free, j, allowed):
    """Return (reach, start, steps): the cell catching grid speeds j.. furthest (reach = count)."""
    run_low = np.maximum.accumulate(low[j:], axis=0)
    run_high = np.minimum.accumulate(high[j:], axis=0)
    ok = (run_low <= run_high) & allowed[None, :]
    reach = ok.sum(axis=0)
    s = int(np.argmax(reach))
    free_reach = int(np.argmin(free[j:])) if not free[j:].all() else free.size - j
    if free_reach >= reach[s]:
        return free_reach, 0, 0
    if reach[s] == 0:
        return 0, 0, 0
    e = reach[s] - 1
    return int(reach[s]), s, int((run_low[e, s] + run_high[e, s]) // 2)


def _run_of(low, high, free, start, steps, j):
    """Return the grid index range (a, b) around j that cell (start, steps) catches robustly."""
    if steps == 0:
        caught = free
    else:
        caught = (low[:, start] <= steps) & (steps <= high[:, start])
    a = j
    while a > 0 and caught[a - 1]:
        a -= 1
    b = j
    while b + 1 < caught.size and caught[b + 1]:
        b += 1
    return a, b


def fewest_rows(
    cmap: CatchMap,
    speed_margin: float,
    timing_margin: float,
    v_max: float | None = None,
    min_t1: float = 0.0,
    top_margin: float | None = None,
) -> tuple[list[RobustRow], bool]:
    """
    Return the fewest robust rows from 0 rad/s (to ``v_max``, else as far as they go), reached.

    ``speed_margin`` (rad/s) and ``timing_margin`` (s) as in the module docstring;
    above ``v_max`` the last row keeps ``top_margin`` (default ``speed_margin``); no
    burning row starts before ``min_t1`` s after the crossing.
    """
    grid, dt = cmap.speeds, cmap.dt
    cells = int(math.ceil(timing_margin / dt - 0.5 - 1e-9)) if timing_margin > 0 else 0
    low, high = timing_window(cmap, cells)
    starts = np.arange(cmap.starts + 1)
    allowed = ((starts - 0.5) * dt >= min_t1 - 1e-12) & (starts >= 1)
    allowed &= starts <= cmap.starts - cells
    margin_cells = int(math.ceil(speed_margin / (grid[1] - grid[0]) - 1e-9))
    top = speed_margin if top_margin is None else top_margin
    top_cells = int(math.ceil(top / (grid[1] - grid[0]) - 1e-9))
    goal = grid.size if v_max is None else int(np.searchsorted(grid, v_max - 1e-9))
    picks = []
    j = 0
    while True:
        reach, start, steps = _best_from(low, high, cmap.free_caught, j, allowed)
        if not picks and cmap.free_caught[0]:  # below the grid only no burn is safe: U0 first
            reach = int(np.argmin(cmap.free_caught)) if not cmap.free_caught.all() else grid.size
            start, steps = 0, 0
        top = j + reach - 1 - margin_cells  # the row's last grid speed
        if reach == 0 or top <= (j + margin_cells if picks else 0):
            break
        picks.append((start, steps, j))
        if j + reach - 1 - top_cells >= goal:
            break
        if j + reach >= grid.size:  # the grid's end, not the cell's: no further row
            break
        j = top - margin_cells
    rows = []
    spans = [_run_of(low, high, cmap.free_caught, s, n, j) for s, n, j in picks]
    edges = [0.0]
    for (_, hi_prev), (lo_next, _) in zip(spans[:-1], spans[1:]):
        edges.append(float(grid[(hi_prev + lo_next) // 2]))  # on the grid, mid-overlap
    reached = v_max is None or (bool(spans) and spans[-1][1] - top_cells >= goal)
    last_top = float(grid[max(spans[-1][1] - margin_cells, 0)]) if spans else 0.0
    edges.append(float(v_max) if v_max is not None and reached else round(last_top, 4))
    for k, ((start, steps, _), (lo, hi)) in enumerate(zip(picks, spans)):
        run = (0.0 if lo == 0 else float(grid[lo]), float(grid[hi]))
        rows.append(RobustRow(start, steps, edges[k], edges[k + 1], run))
    return rows, reached


def widest_margin_rows(
    cmap: CatchMap,
    count: int,
    timing_margin: float,
    v_max: float,
    min_t1: float = 0.0,
) -> tuple[list[RobustRow], float, float]:
    """
    Return the rows of at most ``count`` covering 0..``v_max`` with the widest speed margin.

    Bisection on the margin in grid steps. Above ``v_max`` the margin is capped by
    physics (no protocol catches far above the recoverable limit): the last row keeps
    the smaller of the margin and the widest any cell allows there. Returns the rows,
    the margin they were built for and that top margin (rad/s). PendulumError if even
    a zero margin needs more than ``count`` rows.
    """
    grid = cmap.speeds
    step = float(grid[1] - grid[0])
    cells = int(math.ceil(timing_margin / cmap.dt - 0.5 - 1e-9)) if timing_margin > 0 else 0
    low_n, high_n = timing_window(cmap, cells)
    starts = np.arange(cmap.starts + 1)
    allowed = ((starts - 0.5) * cmap.dt >= min_t1 - 1e-12) & (starts >= 1)
    goal = int(np.searchsorted(grid, v_max - 1e-9))
    reach = _best_from(low_n, high_n, cmap.free_caught, goal, allowed)[0]
    room = max(reach - 1, 0)  # grid steps above v_max the best cell still catches

    def fits(margin_cells: int):
        rows, reached = fewest_rows(
            cmap, margin_cells * step, timing_margin, v_max, min_t1, min(margin_cells, room) * step
        )
        return rows if reached and len(rows) <= count else None

    if fits(0) is None:
        raise PendulumError(
            f'{count} protocols cannot cover 0..{v_max:g} rad/s even with no speed margin'
        )
    low, high = 0, 1
    while fits(high) is not None and high * step < 2.0:
        low, high = high, high * 2
    while high - low > 1:
        middle = (low + high) // 2
        low, high = (middle, high) if fits(middle) is not None else (low, middle)
    return fits(low), low * step, min(low, room) * step


def rows_to_table(rows: list[RobustRow], dt: float, source: str) -> ProtocolTable:
    """Return the protocol table of robust rows (t1 and tau on their cells, see catch_map)."""
    return make_table(
        [(r.v_min, r.v_max, *protocol_of_cell(r.start, r.steps, dt)) for r in rows], source=source
    )


def worst_margin(rows: list[RobustRow]) -> float:
    """Return the smallest distance (rad/s) from a row to the end of its protocol's run."""
    if not rows:
        return 0.0
    gaps = [r.run[1] - r.v_max for r in rows]
    gaps += [r.v_min - r.run[0] for r in rows if r.v_min > 0]
    return round(min(gaps), 9)


def table_margins(
    table: ProtocolTable,
    params: PendulumParams,
    timing_margin: float,
    step: float = 0.01,
    reach: float = 1.0,
    horizon: float = 4.0,
) -> list[tuple[float, float]]:
    """
    Measure each row's speed margins (below, above; rad/s) with the exact evaluator.

    A speed counts as caught by a row's protocol when the compiled exact evaluator
    catches it in both directions with t1 shifted by -``timing_margin``, 0 and
    +``timing_margin`` s and by every whole 1 ms in between (t1 clipped at 0). On a
    grid of ``step`` rad/s through the row's ends, the margin is the largest
    distance d such that every speed within d of the row is caught, searched up to
    ``reach`` rad/s away (a row at 0 has no lower margin: inf); -1 if the row itself
    is not caught.
    """
    shifts = np.unique(
        np.concatenate(
            [[-timing_margin, timing_margin], np.arange(-timing_margin, timing_margin, 1e-3)]
        )
    )
    margins = []
    for p in table:
        offsets = np.arange(-int(round(reach / step)), int(round(reach / step)) + 1) * step
        inside = np.linspace(p.v_min, p.v_max, max(int((p.v_max - p.v_min) / step) + 2, 2))
        speeds = np.concatenate([p.v_min + offsets, inside, p.v_max + offsets])
        speeds = np.unique(np.round(speeds, 9))
        speeds = speeds[speeds > 0]
        grid_v, grid_s = np.meshgrid(speeds, shifts, indexing='ij')
        t1 = np.maximum(p.t1 + grid_s, 0.0) if p.burns else np.zeros_like(grid_s)
        caught = np.ones(speeds.size, dtype=bool)
        for sign in (1.0, -1.0):
            out = evaluate_protocols_compiled(sign * grid_v, t1, p.tau, params, horizon=horizon)
            caught &= out.caught.all(axis=1)
        missed = speeds[~caught]
        inner = missed[(missed >= p.v_min - 1e-9) & (missed <= p.v_max + 1e-9)]
        if inner.size:
            margins.append((-1.0, -1.0))
            continue
        lower = missed[missed < p.v_min]
        upper = missed[missed > p.v_max]
        below = p.v_min - lower.max() - step if lower.size else reach
        above = upper.min() - p.v_max - step if upper.size else reach
        below, above = round(below, 9) + 0.0, round(above, 9) + 0.0  # + 0.0: never -0.0
        margins.append((math.inf if p.v_min == 0 else below, above))
    return margins


def table_cost(
    table: ProtocolTable, params: PendulumParams, step: float = 0.05, horizon: float = 4.0
) -> float:
    """
    Return the mean trip cost J (exact evaluator) over the table's speeds.

    Speeds step/2, 3 step/2, ... below the table's top, each in both directions,
    each with the protocol of its row.
    """
    speeds = np.arange(step / 2, table.coverage[1], step)
    rows = [table[table.lookup(v)] for v in speeds]
    t1 = np.array([p.t1 for p in rows])
    tau = np.array([p.tau for p in rows])
    both = evaluate_protocols_compiled(
        np.concatenate([speeds, -speeds]), np.tile(t1, 2), np.tile(tau, 2), params, None, horizon
    )
    return float(both.cost.mean())


def table_report(
    table: ProtocolTable, params: PendulumParams, timing_margin: float, step: float = 0.01
) -> dict:
    """Return a table's measured margins (rad/s; None: no lower end), worst margin, mean cost J."""
    margins = table_margins(table, params, timing_margin, step)
    finite = [m for pair in margins for m in pair if math.isfinite(m)]
    return {
        'protocols': len(table),
        'covered': list(table.coverage),
        'timing_margin': timing_margin,
        'margins': [[None if math.isinf(a) else float(a), float(b)] for a, b in margins],
        'worst_margin': float(min(finite)) if finite else None,
        'mean_cost': table_cost(table, params),
    }


def robust_table(
    params: PendulumParams,
    objective: str,
    speed_margin: float,
    timing_margin: float,
    v_max: float | None,
    count: int | None = None,
    min_t1: float = 0.0,
    grid_step: float = 0.01,
    source: str = '',
    progress: Progress | None = None,
) -> tuple[ProtocolTable, dict]:
    """
    Return the table of ``objective`` 'count' or 'margin' and its summary.

    The summary holds the margin the rows were built for and the margins the
    exact evaluator measures (:func:`table_report`); ``exact_margin_ok`` says
    whether every measured margin reaches the built one.
    """
    report = progress or silent
    extra = 1.0 if objective == 'margin' else speed_margin
    top = 6.4 if v_max is None else min(v_max + extra + 2 * grid_step, 6.5)
    speeds = np.round(np.arange(1, int(math.floor(top / grid_step + 1e-9)) + 1) * grid_step, 9)
    report(f'minimal-set: catch map of {speeds.size} speeds, all 1 ms burn cells, both ways')
    cmap = catch_map(params, speeds)
    if objective == 'count':
        rows, reached = fewest_rows(cmap, speed_margin, timing_margin, v_max, min_t1)
        if not rows or not reached:
            top = rows[-1].v_max if rows else 0.0
            raise PendulumError(
                f'no robust set reaches {v_max:g} rad/s with speed margin {speed_margin:g} '
                f'rad/s and timing margin {timing_margin:g} s: it ends at {top:g} rad/s'
            )
        built = top = speed_margin
    elif objective == 'margin':
        report(f'minimal-set: bisecting the speed margin of {count} protocols')
        rows, built, top = widest_margin_rows(cmap, int(count), timing_margin, v_max, min_t1)
    else:
        raise PendulumError(f"objective must be 'count' or 'margin', got {objective!r}")
    table = rows_to_table(rows, cmap.dt, source)
    report('minimal-set: measuring the margins with the exact evaluator')
    measured = table_report(table, params, timing_margin, grid_step)
    summary = {
        'objective': objective,
        'speed_margin': round(built, 9),
        'top_margin': round(top, 9),
        'min_t1': min_t1,
        'map_worst_margin': float(worst_margin(rows)),
        **measured,
        'table': table.to_dict()['protocols'],
    }
    inner = [m for pair in measured['margins'] for m in pair if m is not None][:-1]
    summary['exact_margin_ok'] = bool(
        all(m >= built - 1e-9 for m in inner) and measured['margins'][-1][1] >= top - 1e-9
    )
    return table, summary
