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
The minimal protocol set (paper, section IV): few protocols covering many speeds.

The paper's greedy grouping: start with the lowest-speed protocol, raise the
boundary speed until it stops catching, and at that limit switch to the
protocol of the highest speed that still catches it; repeat. Here:

* the candidates are optimised protocols (:mod:`.optimize`), also ones found
  with a shrunken catch band (``energy_margin``) that land mid-region and so
  cover wider speed intervals;
* "catches" means: evaluated exactly (:func:`~.evaluate.evaluate_protocols`)
  on a fine speed grid, in both swing directions;
* every row's interval must lie inside its protocol's catch interval with a
  margin of ``speed_margin`` rad/s on each side, so a protocol is never used at
  the very edge of what it catches (the trigger's speed estimate and crossing
  phase vary a little);
* the finished table is checked with the reference simulator
  (:func:`~.simulator.simulate_from_boundary`) in both directions.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from .errors import PendulumError
from .evaluate import evaluate_protocols
from .feedback import FeedbackRegion
from .optimize import optimize_speeds, OptimizeSettings
from .params import PendulumParams
from .progress import Progress, silent
from .protocols import make_table, ProtocolTable
from .simulator import simulate_from_boundary


@dataclass(frozen=True)
class Candidate:
    """A protocol (t1, tau in s) and the speed it was optimised for (rad/s)."""

    speed: float
    t1: float
    tau: float


@dataclass
class MinimalSet:
    table: ProtocolTable
    covered: tuple[float, float]  # rad/s, the table's range
    chosen: list[Candidate]
    grid_step: float  # rad/s
    speed_margin: float  # rad/s
    target_reached: bool  # covered up to the requested v_max (always True without one)

    def summary(self) -> dict:
        return {
            'protocols': len(self.table),
            'covered': list(self.covered),
            'grid_step': self.grid_step,
            'speed_margin': self.speed_margin,
            'target_reached': self.target_reached,
            'table': self.table.to_dict()['protocols'],
        }


def candidate_pool(
    params: PendulumParams,
    speeds: Sequence[float],
    margins: Sequence[float] = (0.0, 0.3),
    settings: OptimizeSettings = OptimizeSettings(tau_max=2.0),
    seed: int = 0,
    progress: Progress | None = None,
) -> list[Candidate]:
    """Return optimised protocols for ``speeds`` at each catch-band margin (J), no-burn first."""
    pool = [Candidate(0.0, 0.0, 0.0)]
    for margin in margins:
        sweep = optimize_speeds(
            speeds,
            params,
            OptimizeSettings(**{**settings.__dict__, 'energy_margin': float(margin)}),
            seed,
            progress=progress,
        )
        pool += [Candidate(r.speed, r.t1, r.tau) for r in sweep.rows if r.caught and r.tau > 0]
    unique = {}
    for c in pool:
        unique.setdefault((round(c.t1, 9), round(c.tau, 9)), c)
    return list(unique.values())


def catch_matrix(
    candidates: Sequence[Candidate],
    grid: np.ndarray,
    params: PendulumParams,
    window: float = 0.8,
    horizon: float = 4.0,
    region: FeedbackRegion | None = None,
) -> np.ndarray:
    """
    Caught[p, j]: candidate p brings speed grid[j] into the feedback region in both directions.

    Only speeds within ``window`` rad/s of a candidate's own speed are
    evaluated (a protocol's catch interval is far narrower); no-burn
    candidates are evaluated up to ``window`` above their own (zero) speed.
    """
    grid = np.asarray(grid, dtype=float)
    caught = np.zeros((len(candidates), grid.size), dtype=bool)
    rows, cols = [], []
    for p, c in enumerate(candidates):
        reach = window + (2.0 if c.tau == 0 else 0.0)
        near = np.flatnonzero(np.abs(grid - c.speed) <= reach)
        rows.append(np.full(near.size, p))
        cols.append(near)
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    t1 = np.array([c.t1 for c in candidates])[rows]
    tau = np.array([c.tau for c in candidates])[rows]
    speed = grid[cols]
    both = evaluate_protocols(
        np.concatenate([speed, -speed]), np.tile(t1, 2), np.tile(tau, 2), params, region, horizon
    )
    n = speed.size
    caught[rows, cols] = both.caught[:n] & both.caught[n:]
    return caught


def greedy_cover(
    grid: np.ndarray, caught: np.ndarray, margin_cells: int, v_max: float | None = None
) -> tuple[list[tuple[int, float, float]], bool]:
    """
    Group greedily as the paper does, on a speed grid; return rows (candidate, v_min, v_max).

    The first row starts at 0 rad/s and must catch from the first grid point;
    each next row starts where the previous stops. A candidate may take over
    at grid index j only if it catches j - margin .. j, and it keeps the row
    up to index e where it still catches e + margin; the one reaching furthest
    wins (ties: the one with more room below). Returns the rows and whether
    ``v_max`` was reached.
    """
    rows: list[tuple[int, float, float]] = []
    j = 0
    m = margin_cells
    stop_index = grid.size - 1 if v_max is None else int(np.searchsorted(grid, v_max - 1e-12))
    while j <= stop_index:
        best = None
        for p in range(caught.shape[0]):
            low = max(j - m, 0)
            if not caught[p, low:j + 1].all():
                continue
            misses = np.flatnonzero(~caught[p, j:])
            run_end = j + (misses[0] - 1 if misses.size else grid.size - 1 - j)
            end = run_end - m
            if end < j:
                continue
            below = np.flatnonzero(~caught[p, : j + 1][::-1])
            room = below[0] if below.size else j + 1
            key = (end, room)
            if best is None or key > best[0]:
                best = (key, p, end)
        if best is None:
            break
        _, p, end = best
        v_min = 0.0 if not rows else rows[-1][2]
        v_hi = float(grid[min(end + 1, grid.size - 1)])
        if v_max is not None and v_hi >= v_max:
            rows.append((p, v_min, float(v_max)))
            return rows, True
        rows.append((p, v_min, v_hi))
        j = end + 1
    return rows, v_max is None


def build_minimal_set(
    candidates: Sequence[Candidate],
    params: PendulumParams,
    v_max: float | None = None,
    grid_step: float = 0.01,
    speed_margin: float = 0.05,
    grid_top: float = 6.5,
    horizon: float = 4.0,
    source: str = '',
    progress: Progress | None = None,
) -> MinimalSet:
    """Greedy minimal set from ``candidates``; ``v_max`` None = as far as any candidate catches."""
    if not candidates:
        raise PendulumError('no candidate protocols to group')
    if not (
        math.isfinite(grid_step)
        and grid_step > 0
        and math.isfinite(speed_margin)
        and speed_margin >= 0
    ):
        raise PendulumError('grid step must be > 0 and speed margin >= 0 (rad/s)')
    top = grid_top if v_max is None else v_max + speed_margin + grid_step
    grid = np.round(np.arange(1, int(math.floor(top / grid_step)) + 1) * grid_step, 9)
    report = progress or silent
    report(
        f'minimal-set: catch matrix of {len(candidates)} candidates on {grid.size} speeds, '
        'both directions'
    )
    caught = catch_matrix(candidates, grid, params, horizon=horizon)
    margin_cells = int(math.ceil(speed_margin / grid_step - 1e-9))
    rows, reached = greedy_cover(grid, caught, margin_cells, v_max)
    chosen = [candidates[p] for p, _, _ in rows]
    table = make_table([(a, b, c.t1, c.tau) for (p, a, b), c in zip(rows, chosen)], source=source)
    covered = (0.0, rows[-1][2]) if rows else (0.0, 0.0)
    return MinimalSet(table, covered, chosen, grid_step, speed_margin, reached)


@dataclass
class Verification:
    speeds: np.ndarray  # rad/s, checked in both directions
    caught_positive: np.ndarray
    caught_negative: np.ndarray

    @property
    def all_caught(self) -> bool:
        return bool(self.caught_positive.all() and self.caught_negative.all())

    def failures(self) -> list[float]:
        bad = ~(self.caught_positive & self.caught_negative)
        return [float(v) for v in self.speeds[bad]]

    def summary(self) -> dict:
        return {
            'checked_speeds': int(self.speeds.size),
            'directions': 2,
            'all_caught': self.all_caught,
            'failures': self.failures(),
            'range': [float(self.speeds.min()), float(self.speeds.max())]
            if self.speeds.size
            else [],
        }


def verification_speeds(table: ProtocolTable, step: float) -> np.ndarray:
    """Return a speed grid over the table's range, half a step off the build grid's points."""
    low, high = table.coverage
    speeds = np.arange(max(low, step / 2), high, step)
    return np.append(speeds, high) if speeds.size == 0 or speeds[-1] < high else speeds


def verify_table(
    table: ProtocolTable,
    params: PendulumParams,
    speeds: Sequence[float],
    duration: float = 6.0,
    progress: Progress | None = None,
) -> Verification:
    """Reference-simulator check: every speed, both directions, caught within ``duration`` s."""
    speeds = np.asarray(speeds, dtype=float)
    report = progress or silent
    positive = np.zeros(speeds.size, dtype=bool)
    negative = np.zeros(speeds.size, dtype=bool)
    for i, v in enumerate(speeds):
        positive[i] = simulate_from_boundary(params, table, float(v), duration).caught
        negative[i] = simulate_from_boundary(params, table, -float(v), duration).caught
        if (i + 1) % 50 == 0 or i + 1 == speeds.size:
            report(
                f'minimal-set: verified {i + 1}/{speeds.size} speeds with the reference simulator'
            )
    return Verification(speeds, positive, negative)
