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
Which 1 ms burn cells catch which boundary speed: the catch map of the robust sets.

The trigger switches the burn on the 1 ms control grid, so a protocol acts through
its cell (c, n): the burn covers control steps c .. c + n - 1 after the boundary
sample (c >= 1), n steps long. A protocol whose t1 is ``(c - 1/2) dt`` and whose tau
is ``n dt`` lands on that cell for every boundary speed, whatever the few
nanoseconds of the trigger's crossing estimate (:func:`protocol_of_cell`).

For one boundary speed and one start c, the burn removes energy step by step
(-u_max against the motion), and once it ends the pendulum coasts at constant
energy, so it is caught exactly when that energy lies in the catch band
(:func:`~pendulum_ros.core.energy_budget.catch_energy_band`, with the sample-grid
allowance) -- or, if it comes back into view while still burning, when that first
visible state lies in the feedback region. The caught burn lengths of a start form
one run n = first .. last; :func:`catch_map` tabulates that run for every speed of a
grid and every start, in both swing directions, in one compiled loop (RK4 at 1 ms,
the plant's and the exact evaluator's integrator). A second run (after the
pendulum turned back under the burn) is ignored: the map may only under-state
what a cell catches, and every table built from it is checked with the exact
evaluator afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from .controller import boundary_state
from .energy_budget import catch_energy_band
from .feedback import FeedbackRegion
from .params import PendulumParams
from .trial_kernel import njit, rk4_from, wrap


@njit(cache=True)
def _runs(theta0, omega0, torque, starts, burns, free_steps, c, first, last, free_caught):
    # c: dt, window, a, inertia, m g l, band low, band high, region half width,
    #    region slope, region half height. first/last[i, s]: the run of caught
    #    burn lengths from start cell s (-1: none; s = 0: the burn starts on the
    #    boundary sample itself); free_caught[i]: no burn catches.
    window = c[1]
    for i in range(theta0.shape[0]):
        th = np.empty(starts + 1)
        om = np.empty(starts + 1)
        seen_dark = np.zeros(starts + 1, dtype=np.bool_)
        theta, omega, dark = theta0[i], omega0[i], False
        back = free_steps
        free_caught[i] = False
        for k in range(free_steps):
            visible = abs(wrap(theta) - math.pi) <= window
            if k <= starts:
                th[k], om[k], seen_dark[k] = theta, omega, dark
            if dark and visible:
                back = k
                offset = wrap(theta) - math.pi
                free_caught[i] = abs(offset) <= c[7] and abs(omega - c[8] * offset) <= c[9]
                break
            dark = dark or not visible
            theta, omega = rk4_from(theta, omega, math.sin(theta), 0.0, c[2], c[3], 0.0, c[0])
        for s in range(starts + 1):
            first[i, s] = -1
            last[i, s] = -1
        for s in range(0, min(starts, back - 1) + 1):
            theta, omega, dark = th[s], om[s], seen_dark[s]
            found = False
            for j in range(burns + 1):
                visible = abs(wrap(theta) - math.pi) <= window
                if dark and visible:  # back in view while burning: every n >= j ends here
                    offset = wrap(theta) - math.pi
                    if abs(offset) <= c[7] and abs(omega - c[8] * offset) <= c[9]:
                        if not found:
                            first[i, s] = max(j, 1)
                            last[i, s] = burns
                        elif last[i, s] == j - 1:
                            last[i, s] = burns
                    break
                if j >= 1:
                    e = 0.5 * c[3] * omega * omega + c[4] * math.cos(theta)
                    if c[5] <= e <= c[6]:
                        if not found:
                            first[i, s] = j
                            last[i, s] = j
                            found = True
                        elif last[i, s] == j - 1:
                            last[i, s] = j
                    elif found or e < c[5]:
                        break
                if j == burns:
                    break
                dark = dark or not visible
                theta, omega = rk4_from(
                    theta, omega, math.sin(theta), torque[i], c[2], c[3], 0.0, c[0]
                )


@dataclass(frozen=True)
class CatchMap:
    """
    The caught burn lengths of every start cell, for a grid of boundary speeds.

    ``first[j, s]`` .. ``last[j, s]``: the burn lengths n (control steps) that
    catch speed ``speeds[j]`` (rad/s) in *both* swing directions when the burn
    starts at step s (-1: none; s = 0 is a burn from the boundary sample on, which
    t1 = 0 gives when the crossing estimate rounds to the sample's own
    nanosecond: only a timing error reaches it); ``free_caught[j]``: no burn
    catches it in both directions. ``dt``: the control period, s.
    """

    speeds: np.ndarray
    first: np.ndarray
    last: np.ndarray
    free_caught: np.ndarray
    dt: float

    @property
    def starts(self) -> int:
        """Return the latest start cell tabulated."""
        return self.first.shape[1] - 1


def protocol_of_cell(start: int, steps: int, dt: float) -> tuple[float, float]:
    """Return (t1, tau) in s that lands on burn cell (start, steps) for every speed."""
    if steps == 0:
        return 0.0, 0.0
    return round((start - 0.5) * dt, 9), round(steps * dt, 9)


def catch_map(
    params: PendulumParams,
    speeds: Sequence[float],
    t1_max: float = 0.8,
    tau_max: float = 1.2,
    horizon: float = 4.0,
    energy_margin: float = 0.0,
    region: FeedbackRegion | None = None,
    on_sample_grid: bool = True,
) -> CatchMap:
    """
    Tabulate the caught burn runs of ``speeds`` (rad/s, > 0) for starts up to ``t1_max`` s.

    ``energy_margin`` (J) shrinks the catch band on both sides; ``tau_max`` (s)
    is the longest burn tried, ``horizon`` (s) how long a burn-free trip may take;
    ``on_sample_grid`` as in :func:`~pendulum_ros.core.energy_budget.catch_energy_band`.
    """
    region = region or FeedbackRegion.for_params(params)
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
        raise ValueError('speeds must be finite and > 0 (rad/s)')
    dt = params.control_period
    starts = int(math.ceil(t1_max / dt + 0.5))
    burns = int(round(tau_max / dt))
    low, high = catch_energy_band(params, region, energy_margin, on_sample_grid)
    constants = np.array(
        [
            dt,
            params.visible_half_width,
            params.gravity_over_length,
            params.inertia,
            params.mass * params.gravity * params.length,
            low,
            high,
            region.half_width,
            region.slope,
            0.5 * region.edge_speed,
        ]
    )
    signed = np.concatenate([speeds, -speeds])
    edge = boundary_state(1.0, params)[0] - math.pi
    theta0 = math.pi + np.sign(signed) * edge
    torque = -np.sign(signed) * params.max_torque
    first = np.empty((signed.size, starts + 1), dtype=np.int64)
    last = np.empty_like(first)
    free = np.empty(signed.size, dtype=np.bool_)
    free_steps = int(round(horizon / dt)) + 1
    _runs(theta0, signed.copy(), torque, starts, burns, free_steps, constants, first, last, free)
    n = speeds.size
    both_first = np.maximum(first[:n], first[n:])
    both_last = np.minimum(last[:n], last[n:])
    none = (first[:n] < 0) | (first[n:] < 0) | (both_first > both_last)
    both_first[none] = -1
    both_last[none] = -1
    return CatchMap(speeds, both_first, both_last, free[:n] & free[n:], dt)
