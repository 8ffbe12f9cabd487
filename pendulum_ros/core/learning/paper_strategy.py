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

"""The paper's exploration: a grid of burn starts, burns growing until caught."""

from __future__ import annotations

import numpy as np

from .catch_window import CatchWindow
from .strategy import search_speed, Strategy
from .trials import BinState, Trial, TrialPlan

T1_GRID = tuple(round(0.2 + 0.05 * i, 2) for i in range(9))  # s: 0.2 .. 0.6
TAU_STEP = 0.05  # s
TAU_MAX = 0.6  # s


def fell_short(trial: Trial, window: CatchWindow) -> bool:
    """Tell whether a burnt trial came back below the window (burnt too long)."""
    return trial.energy_back is not None and trial.energy_back < window.low and trial.tau > 0


class PaperStrategy(Strategy):
    """
    Explore as the paper does, bin by bin from the slowest.

    For each t1 of a grid, tau grows from 0 in 0.05 s steps until the pendulum
    is caught (or over-bleeds); the bin's protocol is the cheapest caught trial.
    """

    T1_GRID = T1_GRID
    TAU_STEP = TAU_STEP
    TAU_MAX = TAU_MAX

    def propose(self, state: BinState, rng: np.random.Generator) -> TrialPlan | None:
        """Return the next (t1, tau) of the grid not yet settled, or None when all are."""
        for t1 in self.T1_GRID:
            tried = [t for t in state.trials if t.purpose == 'search' and t.t1 == t1]
            if any(t.caught for t in tried) or any(
                t.stuck or fell_short(t, self.window) for t in tried
            ):
                continue
            tau = round(len(tried) * self.TAU_STEP, 2)
            if tau > self.TAU_MAX + 1e-9:
                continue
            return TrialPlan(
                state.v_low, state.v_high, search_speed(state, rng), t1, tau, 'search'
            )
        caught = [t for t in state.trials if t.caught and t.purpose == 'search']
        if caught:
            best = min(caught, key=lambda t: t.estimated_cost)
            state.protocol = (best.t1, best.tau)
        state.done = True
        return None
