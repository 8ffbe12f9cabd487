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
How good a learned table is: its true cost per bin against the offline optima.

Ground truth is fine here: this judges a finished table, it never feeds the
learner. All costs are true costs from the exact batch evaluator
(``evaluate_protocols``; a table's few speeds go through its compiled twin
``trip_kernel.evaluate_protocols_compiled``, bit for bit the same), J over one
trip out of view, averaged over the
``BIN_SPEEDS`` speeds of a bin (its edges inset by 0.02 rad/s, and between).
A bin is one of the learner's configured bins (the paper's 0.4 rad/s); the
learned table may cover it with one row or, where the learner split the bin,
with several, and is judged by what it fires at each speed.

* bin optimum: the single (t1, tau) that catches every one of the bin's speeds
  at the least mean cost -- what a one-protocol-per-bin table achieves at best.
  The "within 10 %" target is against this.
* per-speed optimum: ``optimize_speeds`` at each of the speeds, averaged -- a
  lower bound no table reaches unless it had a row per speed.
* reference table (optional, e.g. the shipped offline ``config/protocols.yaml``):
  what it fires at the same speeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..evaluate import evaluate_protocols
from ..optimize import optimize_speeds
from ..params import PendulumParams
from ..protocols import ProtocolTable
from ..trip_kernel import evaluate_protocols_compiled

BIN_SPEEDS = 5  # speeds per row at which the bin optimum is judged
COARSE_T1 = np.arange(0.0, 1.0001, 0.02)  # s
COARSE_TAU = np.arange(0.0, 0.8001, 0.01)  # s
FINE_STEP = 0.002  # s, refinement grid around the coarse winner


def bin_speeds(v_low: float, v_high: float, edge_inset: float = 0.02) -> np.ndarray:
    """Speeds (rad/s) at which a row is judged: its edges (inset) and between."""
    return np.linspace(max(v_low + edge_inset, 0.05), v_high - edge_inset, BIN_SPEEDS)


def _mean_cost(speeds: np.ndarray, t1: np.ndarray, tau: np.ndarray, params: PendulumParams):
    """Mean cost over ``speeds`` and whether all are caught, per (t1, tau) candidate."""
    outcome = evaluate_protocols(speeds[None, :], t1[:, None], tau[:, None], params, horizon=6.0)
    return outcome.cost.mean(axis=1), outcome.caught.all(axis=1)


def bin_optimum(
    v_low: float, v_high: float, params: PendulumParams
) -> tuple[float, float, float, bool]:
    """Return (t1, tau, mean cost J, feasible) of the best single protocol for the row."""
    speeds = bin_speeds(v_low, v_high)
    best = None
    for t1_grid, tau_grid in ((COARSE_T1, COARSE_TAU), (None, None)):
        if tau_grid is None:
            if best is None:
                break
            t1_grid = np.clip(best[0] + FINE_STEP * np.arange(-10, 11), 0.0, None)
            tau_grid = np.clip(best[1] + FINE_STEP * np.arange(-5, 6), 0.0, None)
        t1, tau = (a.ravel() for a in np.meshgrid(np.unique(t1_grid), np.unique(tau_grid)))
        cost, caught = _mean_cost(speeds, t1, tau, params)
        if caught.any():
            i = int(np.argmin(np.where(caught, cost, np.inf)))
            if best is None or cost[i] < best[2]:
                best = (float(t1[i]), float(tau[i]), float(cost[i]), True)
    return best or (0.0, 0.0, float('nan'), False)


def table_cost(
    table: ProtocolTable, speeds: np.ndarray, params: PendulumParams
) -> tuple[float, bool, list]:
    """
    Return the mean true cost (J) of what ``table`` fires at ``speeds``, caught, rows used.

    Caught: whether it caught them all; a speed no row covers counts as not caught
    (cost NaN).
    """
    rows = [table.lookup(v) for v in speeds]
    if any(r is None for r in rows):
        return float('nan'), False, sorted({r for r in rows if r is not None})
    t1 = np.array([table[r].t1 for r in rows])
    tau = np.array([table[r].tau for r in rows])
    # A handful of candidates: the compiled trips (bit for bit evaluate_protocols, about
    # 0.2 ms each against 40 ms for numpy's per-step overhead on a batch this small).
    outcome = evaluate_protocols_compiled(speeds, t1, tau, params, horizon=6.0)
    return float(outcome.cost.mean()), bool(outcome.caught.all()), sorted(set(rows))


@dataclass(frozen=True)
class BinCost:
    """One bin: the learned table's mean cost over the bin's speeds beside the optima."""

    v_low: float  # rad/s
    v_high: float
    protocols: tuple[tuple[float, float], ...]  # (t1, tau) s of the learned rows used in the bin
    cost: float  # J, mean over bin_speeds of the learned table
    caught: bool  # ... and whether it caught every one of them
    optimum_t1: float  # s: the bin optimum, one protocol for the bin
    optimum_tau: float
    optimum_cost: float  # J, mean over bin_speeds
    optimum_feasible: bool
    per_speed_cost: float  # J, mean of the per-speed optima over bin_speeds (a lower bound)
    reference_cost: float | None = None  # J, mean of the reference table over bin_speeds
    reference_caught: bool | None = None

    @property
    def excess(self) -> float | None:
        """Learned / bin optimum - 1 (None where no single protocol catches the bin)."""
        if not self.optimum_feasible or self.optimum_cost <= 0:
            return None
        return self.cost / self.optimum_cost - 1.0

    @property
    def per_speed_excess(self) -> float | None:
        return self.cost / self.per_speed_cost - 1.0 if self.per_speed_cost > 0 else None

    @property
    def reference_excess(self) -> float | None:
        if self.reference_cost is None or not self.reference_cost > 0:
            return None
        return self.cost / self.reference_cost - 1.0


def cost_against_optimum(
    table: ProtocolTable,
    params: PendulumParams,
    bins: list[tuple[float, float]] | None = None,
    reference: ProtocolTable | None = None,
    seed: int = 0,
    cache: dict | None = None,
) -> list[BinCost]:
    """
    Return the true cost of ``table`` over every bin beside the optima (module docstring).

    ``bins`` defaults to the table's own rows. ``cache`` (a dict the caller keeps)
    saves the optima of bins and speeds seen before: judging many tables of the same
    bins then costs one evaluation per bin.
    """
    cache = {} if cache is None else cache
    if bins is None:
        bins = [(p.v_min, p.v_max) for p in table.protocols if p.v_max > p.v_min]
    all_speeds = sorted({float(v) for low, high in bins for v in bin_speeds(low, high)})
    new_speeds = [v for v in all_speeds if ('speed', v) not in cache]
    if new_speeds:
        for row in optimize_speeds(new_speeds, params, seed=seed).rows:
            cache[('speed', row.speed)] = row.cost
    result = []
    for low, high in bins:
        speeds = bin_speeds(low, high)
        key = ('bin', low, high)
        if key not in cache:
            cache[key] = bin_optimum(low, high, params)
        cost, caught, used = table_cost(table, speeds, params)
        reference_cost, reference_caught = (None, None)
        if reference is not None:
            reference_cost, reference_caught, _ = table_cost(reference, speeds, params)
        per_speed = float(np.mean([cache[('speed', float(v))] for v in speeds]))
        result.append(
            BinCost(
                low,
                high,
                tuple((table[r].t1, table[r].tau) for r in used),
                cost,
                caught,
                *cache[key],
                per_speed,
                reference_cost,
                reference_caught,
            )
        )
    return result


def format_bin_costs(costs: list[BinCost]) -> list[str]:
    """Return a printable table, one line per bin, and a closing line with the worst excess."""

    def pct(x):
        return '      n/a' if x is None else f'{100 * x:+8.2f}%'

    with_reference = any(c.reference_cost is not None for c in costs)
    header = (
        '  bin rad/s  learned (t1, tau) s                | mean J: learned   '
        'bin optimum (t1, tau)      excess | per-speed opt    excess'
    )
    lines = [header + (' | offline table    excess' if with_reference else '')]
    for c in costs:
        used = ' + '.join(f'({t1:.3f}, {tau:.3f})' for t1, tau in c.protocols) or 'none'
        missed = ' ' if c.caught else '!'
        line = (
            f'  {c.v_low:4.2f}-{c.v_high:4.2f}  {used:<34s} | {c.cost:14.3f}{missed} '
            f'{c.optimum_cost:8.3f} ({c.optimum_t1:.3f}, {c.optimum_tau:.3f}) {pct(c.excess)} '
            f'| {c.per_speed_cost:13.3f} {pct(c.per_speed_excess)}'
        )
        if with_reference:
            mark = '' if c.reference_caught in (None, True) else '!'
            line += f' | {c.reference_cost:12.3f}{mark:1s} {pct(c.reference_excess)}'
        lines.append(line)
    feasible = [c.excess for c in costs if c.excess is not None]
    if feasible:
        lines.append(
            f'  worst excess over the bin optimum: {100 * max(feasible):+.2f} % '
            f'({len(feasible)} bins with a feasible optimum; '
            "'!' = the table misses a sampled speed)"
        )
    return lines
