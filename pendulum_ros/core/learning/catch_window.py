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

"""The catch window: energy errors at the return that land in the feedback region."""

from __future__ import annotations

import math

from ..dynamics import energy_error
from ..energy_budget import catch_edge_speed
from ..feedback import FeedbackRegion
from ..params import PendulumParams


class CatchWindow:
    """
    Energy errors e = E - E_upright at the return that land in the feedback region (J).

    Returning toward upright at the window edge with speed s has
    e = 1/2 m l^2 s^2 + e_edge, where e_edge = E(pi -+ w, 0) - E_upright < 0, and
    the region admits 0 < s <= h: the band of
    :func:`~pendulum_ros.core.energy_budget.catch_energy_band` in energy errors,
    ``margin`` J inside it on both sides.

    It is the band at the window edge itself, without the sample grid's allowance
    (``on_sample_grid=False``, 0.011 J off the top): the learner's margin (0.05 J by
    default) is several times that, and the learner judges a catch by the return
    sample itself. Planning with the allowance as well moves the learned tables
    (bench/bench_learning.py, 10 seeds: 63.5 instead of 66 trials for 0-5 rad/s, and
    about one percentage point more cost over the bin optimum).
    """

    def __init__(self, params: PendulumParams, region: FeedbackRegion, margin: float):
        self.params = params
        self.edge = float(energy_error(math.pi + params.visible_half_width, 0.0, params))
        h = catch_edge_speed(params, region, on_sample_grid=False)
        self.low = self.edge + margin
        self.high = self.edge + 0.5 * params.inertia * h**2 - margin

    @property
    def middle(self) -> float:
        """Return the middle of the window (J)."""
        return 0.5 * (self.low + self.high)

    def exit_energy(self, speed: float) -> float:
        """Return the energy error e0 (J) of a crossing at |theta'_0| = ``speed`` (rad/s)."""
        return 0.5 * self.params.inertia * speed**2 + self.edge

    def removal_interval(
        self, v_low: float, v_high: float, high: float | None = None
    ) -> tuple[float, float]:
        """
        Return the energy (J) one protocol must remove for a whole bin to land inside.

        ``high`` (J): a lower top of the window than its own, e.g. one seen on the plant.
        """
        top = self.high if high is None else high
        return (self.exit_energy(v_high) - top, self.exit_energy(v_low) - self.low)

    def max_coasting_exit_speed(self) -> float:
        """
        Return the fastest exit (rad/s) that comes back inside the window without a burn.

        Coasting keeps the energy, so the return energy is the exit energy.
        """
        return math.sqrt(2.0 * (self.high - self.edge) / self.params.inertia)
