"""How good a learned table is: its true cost per row against two offline optima.

Ground truth is fine here: this judges a finished table, it never feeds the
learner. All costs are true costs from the exact batch evaluator
(``evaluate_protocols``), J over one trip out of view.

* per-speed optimum: ``optimize_speeds`` at the row's centre speed, against the
  learned protocol's cost at that speed. A lower bound no single protocol per
  bin can reach where the optimum changes fast inside the bin (e.g. the bin
  1.6-2.0 rad/s, whose centre needs no burn but whose top does).
* bin optimum: the single (t1, tau) that catches every sampled speed of the row
  (both bin edges included, inset by ``edge_inset``) at the least mean cost --
  what a one-protocol-per-bin table can achieve at best -- against the learned
  protocol's mean cost over the same speeds. This is the yardstick of the
  "within 10 %" target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .evaluate import evaluate_protocols
from .optimize import optimize_speeds
from .params import PendulumParams
from .protocols import ProtocolTable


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


def bin_optimum(v_low: float, v_high: float, params: PendulumParams) -> tuple[float, float, float, bool]:
    """(t1, tau, mean cost J, feasible) of the best single protocol for the row (grid, then refined)."""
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
    return best or (0.0, 0.0, float("nan"), False)


@dataclass(frozen=True)
class RowCost:
    v_low: float  # rad/s
    v_high: float
    speed: float  # rad/s, the row's centre, where both are evaluated
    t1: float  # s, learned
    tau: float  # s
    cost: float  # J, true cost of the learned protocol over the trip
    caught: bool
    optimum_t1: float  # s
    optimum_tau: float
    optimum_cost: float  # J
    optimum_caught: bool
    bin_cost: float  # J, learned protocol's mean cost over bin_speeds
    bin_caught: bool  # ... and whether it caught all of them
    bin_optimum_t1: float
    bin_optimum_tau: float
    bin_optimum_cost: float  # J, mean over bin_speeds
    bin_optimum_feasible: bool

    @property
    def bin_excess(self) -> float | None:
        """learned / bin optimum - 1, mean costs over the row's speeds (None if infeasible)."""
        if not self.bin_optimum_feasible or self.bin_optimum_cost <= 0:
            return None
        return self.bin_cost / self.bin_optimum_cost - 1.0

    @property
    def excess(self) -> float | None:
        """cost / optimum - 1 (None where the optimum does not catch)."""
        return self.cost / self.optimum_cost - 1.0 if self.optimum_caught and self.optimum_cost > 0 else None


def cost_against_optimum(
    table: ProtocolTable, params: PendulumParams, seed: int = 0, cache: dict | None = None
) -> list[RowCost]:
    """True cost of every row of ``table`` beside both optima (see the module docstring).

    ``cache`` (a dict the caller keeps) saves the optima of rows seen before:
    judging many tables of the same bins then costs one evaluation per row.
    """
    cache = {} if cache is None else cache
    rows = [p for p in table.protocols if p.v_max > p.v_min]
    speeds = np.array([max(0.5 * (p.v_min + p.v_max), 1e-3) for p in rows])
    learned = evaluate_protocols(speeds, np.array([p.t1 for p in rows]), np.array([p.tau for p in rows]), params, horizon=6.0)
    new_speeds = [float(v) for v in speeds if ("speed", float(v)) not in cache]
    if new_speeds:
        for row in optimize_speeds(new_speeds, params, seed=seed).rows:
            cache[("speed", row.speed)] = row
    result = []
    for i, (p, v) in enumerate(zip(rows, speeds)):
        o = cache[("speed", float(v))]
        key = ("bin", p.v_min, p.v_max)
        if key not in cache:
            cache[key] = bin_optimum(p.v_min, p.v_max, params)
        bin_cost, bin_caught = _mean_cost(bin_speeds(p.v_min, p.v_max), np.array([p.t1]), np.array([p.tau]), params)
        result.append(RowCost(
            p.v_min, p.v_max, float(v), p.t1, p.tau, float(learned.cost[i]), bool(learned.caught[i]),
            o.t1, o.tau, o.cost, o.caught, float(bin_cost[0]), bool(bin_caught[0]), *cache[key],
        ))
    return result


def format_row_costs(costs: list[RowCost]) -> list[str]:
    """A printable table, one line per row, and a closing line with the worst excess."""
    def pct(x):
        return "    n/a" if x is None else f"{100 * x:+7.2f}%"

    lines = [
        "  bin rad/s   learned t1    tau  | bin mean J: learned  optimum (t1, tau)        excess | centre J: learned  per-speed opt  excess",
    ]
    for c in costs:
        lines.append(
            f"  {c.v_low:4.2f}-{c.v_high:4.2f}  {c.t1:7.4f} {c.tau:7.4f}  | {c.bin_cost:16.3f}{'' if c.bin_caught else '!'} "
            f"{c.bin_optimum_cost:8.3f} ({c.bin_optimum_t1:.3f}, {c.bin_optimum_tau:.3f}) {pct(c.bin_excess)} "
            f"| {c.cost:15.3f}  {c.optimum_cost:13.3f}  {pct(c.excess)}"
        )
    feasible = [c.bin_excess for c in costs if c.bin_excess is not None]
    if feasible:
        lines.append(
            f"  worst excess over the bin optimum: {100 * max(feasible):+.2f} % ({len(feasible)} bins with a feasible optimum; "
            "'!' = the learned protocol misses a sampled speed)"
        )
    return lines
