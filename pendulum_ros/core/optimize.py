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
in the paper the minimiser is Nelder-Mead inside basin hopping (scipy):
:func:`optimize_speeds`, started from :func:`physics_guess`.

Why it is fast. Basin hopping does not call the evaluator: it looks the cost up
in the surrogate :class:`~pendulum_ros.core.cost_map.CostMap` of each speed
(:func:`~pendulum_ros.core.cost_map.cost_maps`, microseconds per call), and the
winner -- with its neighbouring cells, the map's own minimum and its valley
(:func:`~pendulum_ros.core.cost_map.valley_cells`) -- is re-evaluated with the
exact evaluator, whose value is the one reported. The records and their CSV file
are in :mod:`~pendulum_ros.core.optimum_file`, the settings in
:mod:`~pendulum_ros.core.optimize_settings`.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.optimize import basinhopping, minimize

from .cost_map import cost_maps, CostMap, valley_cells
from .energy_budget import burn_time_to_remove, catch_energy_band, exit_energy
from .errors import PendulumError
from .evaluate import evaluate_protocols
from .feedback import FeedbackRegion
from .optimize_settings import OptimizeSettings
from .optimum_file import SpeedResult, SweepResult
from .params import PendulumParams
from .progress import Progress, silent

#: The paper's sweep: 31 boundary speeds from 0.5 to 5 rad/s.
PAPER_SPEEDS = np.linspace(0.5, 5.0, 31)  # rad/s


def physics_guess(
    cost_map: CostMap, params: PendulumParams, region: FeedbackRegion
) -> tuple[float, float]:
    """
    Return the search's starting point: a burn centred on the bottom removing the excess.

    A burn of -u_max against the motion removes u_max per radian swept, and the
    bottom is where the pendulum sweeps fastest (the paper's Eq. 3).
    """
    low, high = catch_energy_band(params, region, cost_map.settings.energy_margin)
    excess = exit_energy(cost_map.speed, params) - 0.5 * (low + high)
    if excess <= 0:
        return 0.0, 0.0
    tau = min(burn_time_to_remove(excess, cost_map.speed, params), cost_map.settings.tau_max)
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


def optimize_speeds(
    speeds: Sequence[float],
    params: PendulumParams,
    settings: OptimizeSettings = OptimizeSettings(),
    seed: int = 0,
    region: FeedbackRegion | None = None,
    progress: Progress | None = None,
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
    report = progress or silent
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
            # 'seed', not 'rng': scipy < 1.15 (ROS 2 Jazzy's 1.11) has no 'rng'; newer
            # ones pass a Generator given as seed on unchanged (same results).
            seed=np.random.default_rng(child),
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
