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
What the trials have shown of the true plant, where it is not the model.

The bisect strategy plans with the model: the catch window's energies, a burn's
first guess (:func:`~pendulum_ros.core.energy_budget.burn_time_to_remove`) and a
secant on the energy removed through "no burn removes nothing". On a plant that is
not the model the learner corrects each from its own trials, in the model's
energies (what it measures), each behind a :class:`~.config.LearnerConfig` field:

* ``ceiling_reserve`` > 0 -- the window's top: a return inside the model's window
  that feedback does not hold, in its upper half, was too fast for this plant; the
  strategy plans for ``ceiling_reserve`` J below the lowest such return
  (:meth:`SeenPlant.top`);
* ``correct_model`` -- what an unburnt trip loses (friction takes energy on every
  revolution): the nearest unburnt designed trial's e0 - e1 is the secant's
  zero-burn point (:meth:`SeenPlant.zero_burn_loss`) instead of 0; and the first
  burn of a bin is the model's guess scaled by how much the last burn that came
  back removed against what the model said it would (:meth:`SeenPlant.first_tau`:
  an actuator gain, or a different m l^2, scales the energy a burn removes);
* ``floor_search`` -- the unburnt outcomes that :mod:`.floor_search` probes from.

With every field off nothing here changes a plan (the nominal session bit for bit).
"""

from __future__ import annotations

import math

from .catch_window import CatchWindow
from .floor_search import floor_probe, Unburnt
from .trials import Trial
from ..energy_budget import burn_time_to_remove
from ..params import PendulumParams

#: The burn efficiency (measured over the model's energy removed) is kept in this range.
EFFICIENCY_RANGE = (0.3, 3.0)
#: J: a bin is split before its search only if its returns are predicted to spread this
#: much more than the window is wide (a slow edge a little below it is still held).
SPREAD_SLACK = 0.05


class SeenPlant:
    """The learner's corrections of the model from its trials (see the module)."""

    def __init__(self, params: PendulumParams, config, window: CatchWindow):
        self.params = params
        self.config = config
        self.window = window
        self.unburnt: list[Unburnt] = []  # every unburnt designed trial that was judged
        self.ceiling: float | None = None  # J: lowest return seen too fast to hold
        self.last_burn: tuple[float, float, float] | None = None  # (speed, tau, removed)
        # (protocol, target speed rad/s) -> return energy error J of burnt edge checks
        self.checks: dict[tuple[tuple[float, float], float], float] = {}
        self.spread_ratio: float | None = None  # return spread over exit spread, last bin

    def record(self, trial: Trial, held_too_fast: bool) -> None:
        """Take a designed trial (``held_too_fast``: back in the window's top half, not held)."""
        config = self.config
        speed = abs(trial.boundary_speed)
        if (config.floor_search or config.correct_model) and trial.tau == 0.0:
            back = trial.energy_back
            lost = not trial.caught and (
                trial.stuck or (back is not None and back < self.window.low)
            )  # the learner's floor rule (acceptance.too_slow_without_burn)
            self.unburnt.append(Unburnt(speed, trial.caught, lost, trial.energy_out, back))
        if config.ceiling_reserve > 0.0 and held_too_fast:
            self.ceiling = min(self.ceiling or math.inf, trial.energy_back)
        if config.correct_model and trial.tau > 0.0 and trial.energy_removed is not None:
            self.last_burn = (speed, trial.tau, trial.energy_removed)
            if trial.purpose in ('verify', 'descend'):
                self._check(trial)

    def _check(self, trial: Trial) -> None:
        """Remember an edge check; with both edges of one protocol, the spread ratio."""
        protocol = (trial.t1, trial.tau)
        self.checks[(protocol, trial.target_speed)] = trial.energy_back
        for (other, speed), back in self.checks.items():
            if other == protocol and speed != trial.target_speed:
                exit_energy = self.window.exit_energy
                exits = exit_energy(trial.target_speed) - exit_energy(speed)
                if exits != 0.0:
                    self.spread_ratio = (trial.energy_back - back) / exits

    def spread_split(self, state, edges: tuple[float, float], top: float) -> float | None:
        """
        Return where to split a bin before its search (rad/s), None for not at all.

        With ``correct_model``: the last bin whose two edges one protocol brought back
        tells how far apart the returns of a bin's edges land for the exits' energy
        apart (:attr:`spread_ratio`); a bin predicted to spread more than the window
        from ``window.low`` to ``top`` J (plus :data:`SPREAD_SLACK`) is split in two,
        as its failed slow-edge check would split it, trials later.
        """
        if not self.config.correct_model or self.spread_ratio is None:
            return None
        if state.v_high - state.v_low < 2.0 * self.config.min_bin_width - 1e-9:
            return None
        slow, fast = edges
        exits = self.window.exit_energy(fast) - self.window.exit_energy(slow)
        if self.spread_ratio * exits <= top - self.window.low + SPREAD_SLACK:
            return None
        return round(0.5 * (state.v_low + state.v_high), 6)

    def top(self) -> float:
        """Return the highest return energy error (J) to plan for (the window's, or lower)."""
        if self.ceiling is None:
            return self.window.high
        return min(self.window.high, self.ceiling - self.config.ceiling_reserve)

    def floor_probe(self, v_low: float, v_high: float) -> float | None:
        """Return the next unburnt floor probe's speed in the bin (rad/s), None for none."""
        if not self.config.floor_search:
            return None
        return floor_probe(
            self.unburnt, v_low, v_high, self.config.edge_inset, self.params.inertia
        )

    def zero_burn_loss(self, speed: float) -> float:
        """Return the energy (J) an unburnt trip at ``speed`` rad/s is seen to lose (0: model)."""
        returned = [u for u in self.unburnt if u.energy_back is not None and u.caught]
        if not self.config.correct_model or not returned:
            return 0.0
        nearest = min(returned, key=lambda u: abs(u.speed - speed))
        return max(0.0, nearest.energy_out - nearest.energy_back)

    def first_tau(self, target: float, speed: float) -> float:
        """Return a bin's first burn (s) to remove ``target`` J at ``speed`` rad/s."""
        if not self.config.correct_model or self.last_burn is None:
            return burn_time_to_remove(target, speed, self.params)
        seen_speed, seen_tau, removed = self.last_burn
        said = seen_tau / burn_time_to_remove(1.0, seen_speed, self.params)  # J, the model's
        efficiency = (removed - self.zero_burn_loss(seen_speed)) / said
        efficiency = min(max(efficiency, EFFICIENCY_RANGE[0]), EFFICIENCY_RANGE[1])
        burn = max(target - self.zero_burn_loss(speed), 0.0)
        return burn_time_to_remove(burn, speed, self.params) / efficiency
