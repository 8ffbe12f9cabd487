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
The energy budget of a trip out of view: what must come back, and what a burn removes.

Coasting keeps the energy E, so whether a return is caught follows from E alone
(:func:`catch_energy_band`), and a burn of -u_max against the motion removes u_max
joules per radian swept, most per second at the bottom of the swing
(:func:`burn_time_to_remove`). The offline optimiser and the online learner both plan
with these two functions.
"""

from __future__ import annotations

import math

from .dynamics import energy
from .feedback import FeedbackRegion
from .params import PendulumParams


def catch_edge_speed(
    params: PendulumParams, region: FeedbackRegion, on_sample_grid: bool = True
) -> float:
    """
    Return the fastest speed (rad/s) at the window edge whose return the region catches.

    Entering the window at its edge theta = pi -+ w toward upright, the region
    admits speeds 0 <= |theta'| <= h there. The sensor samples on the control grid,
    so the first sample back in view lies up to one step (|theta'| dt rad) inside
    the edge, where the region's slanted edge has come down by h |theta'| dt / 2w:
    ``on_sample_grid`` caps the speed at h (1 - h dt / 2w), so that a return is
    caught wherever its first sample falls (about 0.011 J off the top of the band
    for the paper's region; it neglects gravity slowing the pendulum within that
    step, which would give back about half of it). Without it: h, the region's
    bound at the edge itself.
    """
    h = region.edge_speed
    if not on_sample_grid:
        return h
    return h * (1.0 - h * params.control_period / (2.0 * region.half_width))


def catch_energy_band(
    params: PendulumParams,
    region: FeedbackRegion,
    margin: float = 0.0,
    on_sample_grid: bool = True,
) -> tuple[float, float]:
    """
    Return the energies (J) whose coast back into view is caught, ``margin`` inside.

    Coasting keeps the energy, so a return is caught when it reaches the edge with
    a speed the region admits there (:func:`catch_edge_speed`): from
    E_edge = m g l cos(pi + w), the energy that just reaches the edge, to
    E_edge + 1/2 m l^2 h^2.

    Parameters
    ----------
    params : PendulumParams
        The model; its control period is the sample grid.
    region : FeedbackRegion
        The feedback region the return must land in.
    margin : float
        J kept inside the band on both sides.
    on_sample_grid : bool
        Allow for the sample grid (default), see :func:`catch_edge_speed`.

    Returns
    -------
    tuple
        (lowest, highest) total energy E in J.

    """
    edge = math.pi + region.half_width
    low = float(energy(edge, 0.0, params))
    high = float(energy(edge, catch_edge_speed(params, region, on_sample_grid), params))
    return low + margin, high - margin


def exit_energy(boundary_speed: float, params: PendulumParams) -> float:
    """Return the energy E (J) of a pendulum leaving view at |theta'_0| = ``boundary_speed``."""
    return float(energy(math.pi + params.visible_half_width, boundary_speed, params))


def burn_time_to_remove(removal: float, boundary_speed: float, params: PendulumParams) -> float:
    """
    Return the burn time (s) that removes ``removal`` J when centred on the bottom.

    A burn of -u_max against the motion removes u_max per radian swept (the work
    u * angle), and the bottom is where the pendulum sweeps fastest, at the speed
    its exit energy gives there (the paper's Eq. 3): tau = removal / (u_max
    theta'_bottom). The first guess of both the optimiser and the learner.
    """
    bottom_energy = float(energy(0.0, 0.0, params))
    bottom_speed = math.sqrt(
        2.0 * (exit_energy(boundary_speed, params) - bottom_energy) / params.inertia
    )
    return removal / params.max_torque / bottom_speed
