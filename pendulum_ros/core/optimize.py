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
Offline learning of the timed feedforward protocols (paper, section IV, offline).

For a boundary speed theta'_0 the protocol (t1, tau) -- burn -u_max sign(theta'_0)
from t1 to t1 + tau after the crossing -- is chosen to minimise

    J_pen(t1, tau) = J(t1, tau) + P [not caught]

where J = sum (Q e^2 + R u^2) dt over the trip out of view (exactly what
:func:`~pendulum_ros.core.evaluate.evaluate_protocols` computes) and P is the
miss penalty for not landing in the feedback region after one revolution. As
in the paper the minimiser is Nelder-Mead inside basin hopping (scipy).

Why it is fast. The trigger switches the burn on the 1 ms control grid, so J
is piecewise constant on 1 ms cells (k_on, n): the step the burn starts and
the number of burnt steps. For one speed all cells are tabulated at once
(:func:`cost_map`): one batched RK4 run advances every start cell k_on through
its burn, column n of the map being "the burn ends now". Once the burn ends
the pendulum coasts at constant energy E, so whether it is caught follows from
E alone (the return speed at the window edge is sqrt(2 (E - E_edge))), and the
coast's cost is Q e^2 times the time to the edge, read from a time-of-flight
table built once. Basin hopping then calls a table lookup (microseconds), and
the winner -- with its neighbouring cells and the map's own minimum -- is
re-evaluated with the exact evaluator, whose value is the one reported.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math
from pathlib import Path
import sys
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import basinhopping, minimize

from .controller import boundary_state, FeedforwardTrigger
from .dynamics import energy, rk4_step, running_cost
from .errors import PendulumError
from .evaluate import evaluate_protocols
from .feedback import FeedbackRegion
from .files import atomic_write_text
from .params import PendulumParams
from .protocols import make_table
from .sensing import is_visible, Measurement

#: The paper's sweep: 31 boundary speeds from 0.5 to 5 rad/s.
PAPER_SPEEDS = np.linspace(0.5, 5.0, 31)  # rad/s

RESULT_FORMAT = 'pendulum_ros/optimize_result/1'
RESULT_COLUMNS = ('theta_dot0', 't1', 'tau', 'cost', 'caught')


class ResultFileError(PendulumError):
    """An optimisation result file is unreadable or malformed."""


@dataclass(frozen=True)
class OptimizeSettings:
    """
    Search space and optimiser settings (SI units).

    ``energy_margin`` shrinks the catch band of return energies on both sides
    (J): protocols found with a margin land well inside the feedback region and
    so catch a wider interval of speeds (used by the minimal set).
    """

    t1_max: float = 1.2  # s, latest burn start
    tau_max: float = 1.5  # s, longest burn
    miss_penalty: float = 1e4  # added to J when the return misses the feedback region
    shaping: float = 1e3  # per J of return-energy distance to the catch band (surrogate only)
    energy_margin: float = 0.0  # J
    hops: int = 20  # basin-hopping iterations per speed
    hop_step: float = 0.05  # s, basin-hopping step size
    temperature: float = 10.0  # basin-hopping acceptance temperature, units of J
    simplex_size: float = 0.02  # s, edge of Nelder-Mead's initial simplex
    refine_radius: int = 2  # exact re-evaluation of +-this many cells around the winners
    horizon: float = 6.0  # s, exact evaluation gives up after this long out of view

    def __post_init__(self) -> None:
        checks = {
            't1_max': self.t1_max > 0,
            'tau_max': self.tau_max > 0,
            'miss_penalty': self.miss_penalty > 0,
            'shaping': self.shaping >= 0,
            'energy_margin': self.energy_margin >= 0,
            'hops': self.hops >= 0,
            'hop_step': self.hop_step > 0,
            'temperature': self.temperature > 0,
            'simplex_size': self.simplex_size > 0,
            'refine_radius': self.refine_radius >= 0,
            'horizon': self.horizon > 0,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                raise PendulumError(f"optimiser setting '{name}' = {value!r} is out of range")


def catch_energy_band(
    params: PendulumParams, region: FeedbackRegion, margin: float = 0.0
) -> tuple[float, float]:
    """
    Return energies (J) whose coast ends in the feedback region.

    Entering the window at its edge theta = pi -+ w, the region admits speeds
    0 <= |theta'| <= h (less h^2 dt / 2w for the first sample lying up to one
    step inside the edge). E_edge = m g l cos(pi + w) is the energy that just
    reaches the edge.
    """
    edge = math.pi + region.half_width
    h = region.edge_speed * (
        1.0 - region.edge_speed * params.control_period / (2.0 * region.half_width)
    )
    low = float(energy(edge, 0.0, params))
    high = float(energy(edge, h, params))
    return low + margin, high - margin


@dataclass(frozen=True)
class CostMap:
    """
    Surrogate penalised cost on the 1 ms cells of one speed (see module docstring).

    ``values[i, n]``: burn starting at step ``first_start + i`` for ``n`` steps
    (columns beyond ``values.shape[1]`` burn past the point of no return).
    ``no_burn_cost`` and ``no_burn_caught`` are exact (the free trip).
    """

    speed: float  # rad/s
    crossing_ns: int
    first_start: int
    values: np.ndarray
    no_burn_cost: float
    no_burn_caught: bool
    bottom_time: float  # s, when the free trip passes the bottom
    dt_ns: int
    settings: OptimizeSettings

    def cell(self, t1: float, tau: float) -> tuple[int, int]:
        """(k_on, n) the trigger's integer-ns schedule gives for (t1, tau) s."""
        start = self.crossing_ns + int(round(t1 * 1e9))
        end = start + int(round(tau * 1e9))
        k_on = -(-start // self.dt_ns)
        return k_on, -(-end // self.dt_ns) - k_on

    def protocol_of_cell(self, k_on: int, n: int) -> tuple[float, float]:
        """(t1, tau) in s that falls exactly on cell (k_on, n): whole ns, robust to rounding."""
        if n == 0:
            return 0.0, 0.0
        t1_ns = max(k_on * self.dt_ns - self.crossing_ns, 0)
        return t1_ns / 1e9, n * self.dt_ns / 1e9

    def value_of_cell(self, k_on: int, n: int) -> float:
        if n <= 0:
            return self.no_burn_value
        i = k_on - self.first_start
        if i >= self.values.shape[0]:  # starts after the free trip is back: no burn
            return self.no_burn_value
        columns = self.values.shape[1]
        if n < columns:
            return float(self.values[i, n])
        # Past the last column every burn is either below the catch band and
        # sinking or already costlier than the best catch: a bound, never the optimum.
        return (
            float(self.values[i, columns - 1]) + self.settings.shaping * (n - columns + 1) * 1e-3
        )

    @property
    def no_burn_value(self) -> float:
        return self.no_burn_cost + (0.0 if self.no_burn_caught else self.settings.miss_penalty)

    def __call__(self, x) -> float:
        """The objective of the basin hopping: penalised cost at (t1, tau) s."""
        t1, tau = float(x[0]), float(x[1])
        s = self.settings
        outside = (
            max(0.0, -t1) + max(0.0, t1 - s.t1_max) + max(0.0, -tau) + max(0.0, tau - s.tau_max)
        )
        t1 = min(max(t1, 0.0), s.t1_max)
        tau = min(max(tau, 0.0), s.tau_max)
        return self.value_of_cell(*self.cell(t1, tau)) + s.shaping * outside

    def best_cell(self) -> tuple[int, int]:
        """The map's own global minimum (k_on, n), no-burn included."""
        i, n = np.unravel_index(int(np.argmin(self.values[:, 1:])), self.values[:, 1:].shape)
        k_on, n = self.first_start + int(i), int(n) + 1
        if self.no_burn_value <= self.values[i, n]:
            return self.first_start, 0
        return k_on, n


def crossing_time_ns(speed: float, params: PendulumParams) -> int:
    """The trigger's crossing estimate for a start on the boundary (ns after the first sample)."""
    theta, omega = boundary_state(speed, params)
    trigger = FeedforwardTrigger(params, make_table([]))
    return trigger.on_sample(Measurement(0, theta, omega)).fired.crossing_time_ns


@lru_cache(maxsize=8)
def _time_of_flight_table(params: PendulumParams, region: FeedbackRegion):
    """
    Coasting time (s) from angle theta to the far window edge 3 pi - w, per energy.

    Rows: energies on a grid over the catch band; columns: a uniform theta grid
    on [pi + w, 3 pi - w]. Built by integrating backwards from the edge.
    """
    low, high = catch_energy_band(params, region)
    energies = np.linspace(low + 1e-3, high + 0.05, 96)
    far_edge = 3.0 * math.pi - region.half_width
    near_edge = math.pi + region.half_width
    theta = np.full(energies.shape, far_edge)
    omega = np.sqrt(2.0 * (energies - energy(far_edge, 0.0, params)) / params.inertia)
    dt = params.control_period
    history = [theta.copy()]
    while np.any(theta > near_edge) and len(history) < 200_000:
        theta, omega = rk4_step(theta, omega, 0.0, params, dt=-dt)
        history.append(theta.copy())
    history = np.array(history)  # (steps, energies), decreasing in time-before-arrival
    times = np.arange(len(history)) * dt
    grid = np.linspace(near_edge, far_edge, 2001)
    table = np.empty((len(energies), len(grid)))
    for j in range(len(energies)):
        path = history[:, j]
        table[j] = np.interp(grid, path[::-1], times[::-1])
    return energies, grid, table


def _coast_time(theta, omega, e_total, params: PendulumParams, region: FeedbackRegion):
    """
    Time (s) to coast from (theta, omega) out of view back to the window edge.

    theta is unwrapped on the positive-direction trip, in (pi + w, 3 pi - w).
    Moving backwards (omega < 0) the path to pi + w mirrors a forward path
    about the bottom 2 pi.
    """
    energies, grid, table = _time_of_flight_table(params, region)
    angle = np.where(omega >= 0.0, theta, 4.0 * math.pi - theta)
    fe = np.clip(
        (e_total - energies[0]) / (energies[1] - energies[0]), 0.0, len(energies) - 1.000001
    )
    ft = np.clip((angle - grid[0]) / (grid[1] - grid[0]), 0.0, len(grid) - 1.000001)
    ie, it = fe.astype(int), ft.astype(int)
    we, wt = fe - ie, ft - it
    return (
        (1 - we) * (1 - wt) * table[ie, it]
        + we * (1 - wt) * table[ie + 1, it]
        + (1 - we) * wt * table[ie, it + 1]
        + we * wt * table[ie + 1, it + 1]
    )


def _free_trips(speeds: np.ndarray, params: PendulumParams, steps: int):
    """The no-burn trips of all (positive) speeds at once, recorded per step."""
    theta = np.full(speeds.shape, boundary_state(1.0, params)[0])
    omega = speeds.astype(float).copy()
    thetas = np.empty((steps + 1, speeds.size))
    omegas = np.empty_like(thetas)
    costs = np.zeros_like(thetas)  # cost of the steps before k
    left = np.zeros(thetas.shape, dtype=bool)  # left view at some step before k
    returned = np.full(speeds.size, -1)
    seen_dark = np.zeros(speeds.size, dtype=bool)
    for k in range(steps + 1):
        thetas[k], omegas[k], left[k] = theta, omega, seen_dark
        visible = is_visible(theta, params)
        back = (returned < 0) & seen_dark & visible
        returned[back] = k
        seen_dark |= ~visible
        if k < steps:
            costs[k + 1] = (
                costs[k] + running_cost(theta, omega, 0.0, params) * params.control_period
            )
            theta, omega = rk4_step(theta, omega, 0.0, params)
        if np.all(returned >= 0):
            return thetas[: k + 1], omegas[: k + 1], costs[: k + 1], left[: k + 1], returned
    return thetas, omegas, costs, left, returned


def cost_maps(
    speeds: Sequence[float],
    params: PendulumParams,
    settings: OptimizeSettings = OptimizeSettings(),
    region: FeedbackRegion | None = None,
) -> list[CostMap]:
    """Tabulate the surrogate penalised cost for every 1 ms cell, one map per |speed|."""
    region = region or FeedbackRegion.for_params(params)
    speeds = np.abs(np.asarray(speeds, dtype=float))
    dt, dt_ns = params.control_period, params.control_period_ns
    horizon_steps = int(round(settings.horizon / dt))
    f_theta, f_omega, f_cost, f_left, f_return = _free_trips(speeds, params, horizon_steps)
    band_low, band_high = catch_energy_band(params, region, settings.energy_margin)
    raw_low, _ = catch_energy_band(params, region)
    burn = -params.max_torque
    max_burn_steps = int(round(settings.tau_max / dt))
    maps = []
    for s, speed in enumerate(speeds):
        crossing = crossing_time_ns(float(speed), params)
        first = -(-crossing // dt_ns)
        back = int(f_return[s]) if f_return[s] >= 0 else len(f_theta) - 1
        last = min(back, first + int(round(settings.t1_max / dt)) + 1)
        starts = np.arange(first, max(last, first + 1))
        theta, omega = f_theta[starts, s].copy(), f_omega[starts, s].copy()
        cost, left = f_cost[starts, s].copy(), f_left[starts, s].copy()
        active = np.ones(starts.size, dtype=bool)
        frozen = np.zeros(starts.size)
        columns = []
        # Branch and bound: a cell's value is at least its cost so far, so once
        # that exceeds the best catch already found no longer burn is useful.
        k_back = int(f_return[s])
        no_burn_caught = bool(
            k_back >= 0 and region.contains(f_theta[k_back, s], f_omega[k_back, s])
        )
        no_burn_cost = float(f_cost[k_back, s]) if k_back >= 0 else float(f_cost[-1, s])
        best = no_burn_cost if no_burn_caught else math.inf
        for n in range(max_burn_steps + 1):
            visible = is_visible(theta, params)
            home = active & left & visible
            if home.any():  # came back into view while burning: exact outcome
                caught = region.contains(theta[home], omega[home])
                frozen[home] = cost[home] + np.where(caught, 0.0, settings.miss_penalty)
                active &= ~home
            left |= ~visible
            e_total = energy(theta, omega, params)
            error = e_total - params.upright_energy
            in_band = (e_total >= band_low) & (e_total <= band_high)
            coast = np.zeros(starts.size)
            if np.any(in_band & active):
                pick = in_band & active
                steps = np.ceil(
                    _coast_time(theta[pick], omega[pick], e_total[pick], params, region) / dt
                )
                coast[pick] = params.energy_weight * error[pick] ** 2 * dt * steps
            distance = np.maximum(band_low - e_total, 0.0) + np.maximum(e_total - band_high, 0.0)
            miss = settings.miss_penalty + settings.shaping * distance
            value = np.where(in_band, cost + coast, cost + miss)
            column = np.where(active, value, frozen)
            columns.append(column)
            if n > 0:
                best = min(
                    best, float(np.min(np.where(column < settings.miss_penalty, column, math.inf)))
                )
            doomed = ((e_total < raw_low - 0.5) & (omega > 0.0)) | (cost > best)
            if n > 0 and not np.any(active & ~doomed):
                break
            cost = cost + np.where(active, running_cost(theta, omega, burn, params) * dt, 0.0)
            theta, omega = rk4_step(theta, omega, burn, params)
        values = np.stack(columns, axis=1)
        bottom = int(np.argmax(np.abs(f_omega[: max(back, 1), s])))
        maps.append(
            CostMap(
                float(speed),
                crossing,
                int(first),
                values,
                no_burn_cost,
                no_burn_caught,
                bottom * dt,
                dt_ns,
                settings,
            )
        )
    return maps


def physics_guess(
    cost_map: CostMap, params: PendulumParams, region: FeedbackRegion
) -> tuple[float, float]:
    """
    Starting point of the search: a burn centred on the bottom removing the excess energy.

    A burn of -u_max against the motion removes u_max per radian swept, and the
    bottom is where the pendulum sweeps fastest (the paper's Eq. 3).
    """
    e0 = float(energy(math.pi + region.half_width, cost_map.speed, params))
    low, high = catch_energy_band(params, region, cost_map.settings.energy_margin)
    excess = e0 - 0.5 * (low + high)
    if excess <= 0:
        return 0.0, 0.0
    bottom_speed = math.sqrt(2.0 * (e0 - float(energy(0.0, 0.0, params))) / params.inertia)
    tau = min(excess / params.max_torque / bottom_speed, cost_map.settings.tau_max)
    return max(cost_map.bottom_time - tau / 2.0, 0.0), tau


def _nelder_mead(simplex_size: float):
    """
    Local minimiser for basinhopping: Nelder-Mead with an initial simplex of given size (s).

    The cost is flat inside each 1 ms cell, so scipy's default simplex (5 % of
    x0) would start inside one cell and stop at once.
    """

    def minimiser(fun, x0, args=(), **_):
        x0 = np.asarray(x0, dtype=float)
        simplex = np.array([x0, x0 + [simplex_size, 0.0], x0 + [0.0, simplex_size]])
        return minimize(
            fun,
            x0,
            args=args,
            method='Nelder-Mead',
            options={'initial_simplex': simplex, 'xatol': 5e-4, 'fatol': 1e-3, 'maxfev': 400},
        )

    return minimiser


@dataclass
class SpeedResult:
    """The optimised protocol of one boundary speed (exact evaluator's figures)."""

    speed: float  # rad/s
    t1: float  # s
    tau: float  # s
    cost: float  # J over the trip (without penalty)
    caught: bool
    surrogate_value: float  # basin hopping's best objective value
    map_minimum: float  # the cost map's global minimum
    hopping_found_map_minimum: bool  # basin hopping reached the map's minimum cell


@dataclass
class SweepResult:
    rows: list[SpeedResult]
    settings: OptimizeSettings
    seed: int
    source: str = ''

    def column(self, name: str) -> np.ndarray:
        return np.array([getattr(r, name) for r in self.rows])

    def to_csv(self) -> str:
        lines = [
            f'# format: {RESULT_FORMAT}',
            f'# source: {self.source}',
            '# theta_dot0 rad/s at the decision boundary; t1, tau s; cost J = sum (Q e^2 + R u^2) dt over the trip',
            ','.join(RESULT_COLUMNS),
        ]
        for r in self.rows:
            lines.append(f'{r.speed!r},{r.t1!r},{r.tau!r},{r.cost!r},{int(r.caught)}')
        return '\n'.join(lines) + '\n'

    def summary(self) -> dict:
        return {
            'format': RESULT_FORMAT,
            'seed': self.seed,
            'count': len(self.rows),
            'caught': int(sum(r.caught for r in self.rows)),
            'no_burn_limit': no_burn_limit(self),
            'hopping_found_map_minimum': int(sum(r.hopping_found_map_minimum for r in self.rows)),
            'rows': [
                {
                    'theta_dot0': r.speed,
                    't1': r.t1,
                    'tau': r.tau,
                    'cost': r.cost,
                    'caught': r.caught,
                }
                for r in self.rows
            ],
        }


def no_burn_limit(result: SweepResult) -> float | None:
    """Highest speed of the sweep whose optimum is no burn (rad/s), None if none."""
    speeds = [r.speed for r in result.rows if r.tau == 0.0 and r.caught]
    return max(speeds) if speeds else None


def save_result(result: SweepResult, path: str | Path) -> None:
    atomic_write_text(path, result.to_csv())


def load_result(path: str | Path) -> list[tuple[float, float, float, float, bool]]:
    """Rows (theta_dot0, t1, tau, cost, caught) of a result CSV; ResultFileError if malformed."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise ResultFileError(
            f'{path}: cannot read optimisation result ({getattr(error, "strerror", None) or error})'
        ) from None
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith('#')]
    if not lines or lines[0].strip() != ','.join(RESULT_COLUMNS):
        raise ResultFileError(f'{path}: expected a CSV header {",".join(RESULT_COLUMNS)!r}')
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        fields_ = line.split(',')
        try:
            if len(fields_) != len(RESULT_COLUMNS):
                raise ValueError
            speed, t1, tau, cost = (float(v) for v in fields_[:4])
            caught = {'0': False, '1': True}[fields_[4].strip()]
        except (ValueError, KeyError):
            raise ResultFileError(
                f'{path}: data row {number - 1} is malformed: {line!r}'
            ) from None
        if (
            not all(math.isfinite(v) for v in (speed, t1, tau, cost))
            or speed == 0
            or t1 < 0
            or tau < 0
        ):
            raise ResultFileError(
                f'{path}: data row {number - 1} has a non-finite or out-of-range value: {line!r}'
            )
        rows.append((speed, t1, tau, cost, caught))
    if not rows:
        raise ResultFileError(f'{path}: no data rows')
    return rows


def optimize_speeds(
    speeds: Sequence[float],
    params: PendulumParams,
    settings: OptimizeSettings = OptimizeSettings(),
    seed: int = 0,
    region: FeedbackRegion | None = None,
    progress: Callable[[str], None] | None = None,
) -> SweepResult:
    """
    Optimal (t1, tau) per boundary speed: basin hopping + Nelder-Mead, then exact re-evaluation.

    Every speed gets its own generator from ``numpy.random.SeedSequence(seed)``,
    so a speed's result does not depend on which others are in the sweep.
    """
    region = region or FeedbackRegion.for_params(params)
    speeds = np.asarray(speeds, dtype=float)
    if (
        speeds.ndim != 1
        or speeds.size == 0
        or not np.all(np.isfinite(speeds))
        or np.any(speeds == 0)
    ):
        raise PendulumError('speeds must be a non-empty list of finite non-zero rad/s values')
    report = progress or (lambda message: None)
    report(f'optimize: tabulating cost maps for {speeds.size} speeds')
    maps = cost_maps(speeds, params, settings, region)
    children = np.random.SeedSequence(seed).spawn(speeds.size)
    candidates: list[list[tuple[int, int]]] = []
    searched = []
    for index, (cost_map, child) in enumerate(zip(maps, children)):
        x0 = physics_guess(cost_map, params, region)
        found = basinhopping(
            cost_map,
            x0,
            niter=settings.hops,
            T=settings.temperature,
            stepsize=settings.hop_step,
            minimizer_kwargs={'method': _nelder_mead(settings.simplex_size)},
            rng=np.random.default_rng(child),
        )
        hop_cell = cost_map.cell(*np.clip(found.x, 0.0, [settings.t1_max, settings.tau_max]))
        map_cell = cost_map.best_cell()
        searched.append(
            (
                float(found.fun),
                cost_map.value_of_cell(*map_cell),
                hop_cell == map_cell
                or cost_map.value_of_cell(*hop_cell) <= cost_map.value_of_cell(*map_cell),
            )
        )
        r = settings.refine_radius
        cells = {(cost_map.first_start, 0)}
        for k_on, n in (hop_cell, map_cell):
            for dk in range(-r, r + 1):
                for dn in range(-r, r + 1):
                    if n + dn >= 0 and k_on + dk >= cost_map.first_start:
                        cells.add((k_on + dk, n + dn) if n + dn > 0 else (cost_map.first_start, 0))
        # The valley is flat along t1 (the paper's appendix): cells within a
        # small fraction of the map's minimum are too close for the surrogate's
        # coast estimate to rank, so the exact evaluator ranks them.
        cells |= valley_cells(cost_map)
        candidates.append(sorted(cells))
        if (index + 1) % 8 == 0 or index + 1 == len(maps):
            report(f'optimize: basin hopping {index + 1}/{len(maps)} speeds')
    # Exact re-evaluation of all candidates of all speeds in one batch.
    flat_speed, flat_t1, flat_tau, owner = [], [], [], []
    for index, (cost_map, cells) in enumerate(zip(maps, candidates)):
        for k_on, n in cells:
            t1, tau = cost_map.protocol_of_cell(k_on, n)
            flat_speed.append(speeds[index])
            flat_t1.append(t1)
            flat_tau.append(tau)
            owner.append(index)
    report(f'optimize: exact evaluation of {len(owner)} candidates')
    outcome = evaluate_protocols(
        np.array(flat_speed),
        np.array(flat_t1),
        np.array(flat_tau),
        params,
        region,
        settings.horizon,
    )
    penalised = outcome.cost + np.where(outcome.caught, 0.0, settings.miss_penalty)
    owner = np.array(owner)
    rows = []
    for index in range(speeds.size):
        mine = np.flatnonzero(owner == index)
        # Lowest penalised cost; ties (equal to the last digit) go to the earlier, shorter burn.
        best = mine[
            np.lexsort((np.array(flat_t1)[mine], np.array(flat_tau)[mine], penalised[mine]))[0]
        ]
        rows.append(
            SpeedResult(
                speed=float(speeds[index]),
                t1=float(flat_t1[best]),
                tau=float(flat_tau[best]),
                cost=float(outcome.cost[best]),
                caught=bool(outcome.caught[best]),
                surrogate_value=searched[index][0],
                map_minimum=searched[index][1],
                hopping_found_map_minimum=bool(searched[index][2]),
            )
        )
    return SweepResult(rows, settings, seed)


def valley_cells(
    cost_map: CostMap, tolerance: float = 0.5, relative: float = 2e-3, at_most: int = 40
) -> set[tuple[int, int]]:
    """
    Near-optimal cells of the map: per burn start the best duration (and +-1 step),
    for the starts whose best lies within tolerance (J) or relative of the minimum.
    """
    values = cost_map.values[:, 1:]
    if values.size == 0:
        return set()
    best_n = np.argmin(values, axis=1)
    best = values[np.arange(values.shape[0]), best_n]
    floor = float(best.min())
    near = np.flatnonzero(best <= floor + max(tolerance, relative * abs(floor)))
    if near.size > at_most:
        near = near[np.linspace(0, near.size - 1, at_most).round().astype(int)]
    cells = set()
    for i in near:
        for dn in (0, 1, 2):  # columns of values[:, 1:] are n - 1
            cells.add((cost_map.first_start + int(i), int(best_n[i]) + dn))
    return {c for c in cells if c[1] > 0}


def stderr_progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)
