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
The optimiser's surrogate: the penalised cost of every 1 ms burn cell of a speed.

The trigger switches the burn on the 1 ms control grid, so the trip's cost J is
piecewise constant on 1 ms cells (k_on, n): the step the burn starts and the
number of burnt steps. For one speed all cells are tabulated at once
(:func:`cost_maps`): one batched RK4 run advances every start cell k_on through
its burn, column n of the map being "the burn ends now". Once the burn ends the
pendulum coasts at constant energy E, so whether it is caught follows from E
alone (:func:`~pendulum_ros.core.energy_budget.catch_energy_band`), and the
coast's cost is Q e^2 times the time to the edge, read from a time-of-flight
table built once (:func:`time_of_flight_table`). The no-burn trips of all speeds
come from one batched run (:func:`free_trips`). :func:`valley_cells` names the
near-optimal cells the exact evaluator must rank.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math
from typing import Sequence

import numpy as np

from .controller import boundary_state, FeedforwardTrigger
from .dynamics import energy, rk4_step, running_cost
from .energy_budget import catch_energy_band
from .feedback import FeedbackRegion
from .optimize_settings import OptimizeSettings
from .params import PendulumParams
from .protocols import make_table
from .sensing import is_visible, Measurement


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
        """Return the objective of the basin hopping: the penalised cost at (t1, tau) s."""
        t1, tau = float(x[0]), float(x[1])
        s = self.settings
        outside = (
            max(0.0, -t1) + max(0.0, t1 - s.t1_max) + max(0.0, -tau) + max(0.0, tau - s.tau_max)
        )
        t1 = min(max(t1, 0.0), s.t1_max)
        tau = min(max(tau, 0.0), s.tau_max)
        return self.value_of_cell(*self.cell(t1, tau)) + s.shaping * outside

    def best_cell(self) -> tuple[int, int]:
        """Return the map's own global minimum cell (k_on, n), no-burn included."""
        i, n = np.unravel_index(int(np.argmin(self.values[:, 1:])), self.values[:, 1:].shape)
        k_on, n = self.first_start + int(i), int(n) + 1
        if self.no_burn_value <= self.values[i, n]:
            return self.first_start, 0
        return k_on, n


def crossing_time_ns(speed: float, params: PendulumParams) -> int:
    """Return the trigger's crossing estimate (ns after the first sample) from the boundary."""
    theta, omega = boundary_state(speed, params)
    trigger = FeedforwardTrigger(params, make_table([]))
    return trigger.on_sample(Measurement(0, theta, omega)).fired.crossing_time_ns


@lru_cache(maxsize=8)
def time_of_flight_table(params: PendulumParams, region: FeedbackRegion):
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


def coast_time(theta, omega, e_total, params: PendulumParams, region: FeedbackRegion):
    """
    Time (s) to coast from (theta, omega) out of view back to the window edge.

    theta is unwrapped on the positive-direction trip, in (pi + w, 3 pi - w).
    Moving backwards (omega < 0) the path to pi + w mirrors a forward path
    about the bottom 2 pi.
    """
    energies, grid, table = time_of_flight_table(params, region)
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


def free_trips(speeds: np.ndarray, params: PendulumParams, steps: int):
    """Run the no-burn trips of all (positive) speeds at once, recorded per step."""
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
    f_theta, f_omega, f_cost, f_left, f_return = free_trips(speeds, params, horizon_steps)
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
                    coast_time(theta[pick], omega[pick], e_total[pick], params, region) / dt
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


def valley_cells(
    cost_map: CostMap, tolerance: float = 0.5, relative: float = 2e-3, at_most: int = 40
) -> set[tuple[int, int]]:
    """
    Return the near-optimal cells of the map.

    Per burn start the best duration (and the next two steps), for the starts whose
    best lies within ``tolerance`` (J) or ``relative`` of the minimum; at most
    ``at_most`` starts, evenly chosen.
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
