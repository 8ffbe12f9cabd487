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
The default exploration: centre the burn on the bottom and solve for its length.

A burn of torque u removes the work u * (angle swept), most per second at the
bottom of the swing; so the burn is centred on the bottom (its time measured from
free trips) and tau is solved for with a secant/bisection on the measured energy
removed; then the strategy descends in cost at the bin's fast edge (the least burn
that still brings it back inside the catch window) and verifies the slow edge with
the winner. A bin whose slow part needs no burn is first split at the fastest exit
that coasts back into the window.
"""

from __future__ import annotations

import math

import numpy as np

from .seen_plant import SeenPlant
from .strategy import search_speed, Strategy
from .trials import BinState, Trial, TrialPlan

TAU_MAX = 1.5  # s, longest burn tried
ENERGY_TOLERANCE = 0.12  # J on the energy removed at the bin's speed
#: Where in its feasible interval the strategy aims the energy removed (0: as
#: little as lands the bin's fast edge in the window, 1: as much as the slow edge
#: survives). Burning dominates the cost (R u_max^2 = 900 J/s), so less is cheaper --
#: measured 0.25 halves the excess over the bin optimum below 2.8 rad/s -- but above
#: 3.6 rad/s the interval is a few tenths of a J wide and 0.25 left protocols that miss
#: a bin edge by the exact evaluator; 0.5 missed none (docs/learning.md).
REMOVAL_FRACTION = 0.5
#: Exits slower than this are hard to aim at from upright (the pendulum falls off the
#: top faster), so a bin's slow edge is checked there.
MIN_VERIFY_SPEED = 0.15  # rad/s
#: Cost descent at a bin's fast edge (BisectStrategy._descend): aim the return this far
#: below the catch window's top (J), accept a return within DESCENT_BAND of the top, and
#: try at most MAX_DESCENT_TRIALS protocols there besides the search's own.
DESCENT_AIM = 0.01  # J
DESCENT_BAND = 0.03  # J
MAX_DESCENT_TRIALS = 4
MAX_SEARCH_TRIALS = 8  # burnt search trials before the best caught one is taken
#: A bin whose slow part needs no burn is split at its coasting limit rounded down to this.
SPLIT_RESOLUTION = 0.01  # rad/s


class BisectStrategy(Strategy):
    """
    Centre the burn on the bottom of the swing and solve for tau on the energy removed.

    The search is a secant inside a bracket on the measured energy removed; then
    the strategy descends in cost at the bin's fast edge and verifies both edges. It
    splits a bin whose edges one protocol cannot both catch, and a bin whose slow
    part needs no burn.
    """

    verifies = True
    TAU_MAX = TAU_MAX
    ENERGY_TOLERANCE = ENERGY_TOLERANCE

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.seen = SeenPlant(self.params, self.config, self.window)  # model corrections

    def record(self, state: BinState, trial: Trial) -> None:
        """Take a trial into account, and what it shows of the plant (:mod:`.seen_plant`)."""
        super().record(state, trial)
        self.seen.record(trial, self._held_too_fast(trial))

    def top(self) -> float:
        """Return the highest return energy error (J) planned for (:meth:`SeenPlant.top`)."""
        return self.seen.top()

    def propose(self, state: BinState, rng: np.random.Generator) -> TrialPlan | None:
        low, high = self.window.removal_interval(state.v_low, state.v_high, self.top())
        target = low + REMOVAL_FRACTION * (high - low)
        searches = [t for t in state.trials if t.purpose == 'search']
        # On a plant that is not the model an unburnt return the window promised may
        # still come back too fast to hold: then the bin burns after all.
        unburnt_too_fast = any(t.tau == 0.0 and self._too_fast(t) for t in state.trials)
        if unburnt_too_fast and state.protocol == (0.0, 0.0):
            state.protocol = None
        if low <= 0.0 and not unburnt_too_fast:
            # Removing nothing lands the whole bin in the window: no burn (it also costs nothing).
            probe = self.seen.floor_probe(state.v_low, state.v_high)
            if probe is not None:  # on a lossy plant, where the slowest catch lies
                return TrialPlan(state.v_low, state.v_high, probe, 0.0, 0.0, 'search')
            if not searches:
                return TrialPlan(
                    state.v_low, state.v_high, search_speed(state, rng), 0.0, 0.0, 'search'
                )
            state.protocol = (0.0, 0.0)
            return self._verify_or_finish(state, rng)
        split = self._coasting_split(state)
        if split is not None and not state.trials:
            # The bin's slow part comes back into the window with no burn at all:
            # give it a row of its own, where a burn costs R u_max^2 per second for nothing.
            state.split_at = split
            state.done = True
            return None
        split = self.seen.spread_split(state, self._edges(state), self.top())
        if split is not None and not state.trials:
            # The returns of the last checked bin say this one's spread more than the window.
            state.split_at = split
            state.done = True
            return None
        if state.protocol is None:
            speed = search_speed(state, rng)
            bottom = self.bottom_time(speed)
            if bottom is None:
                # Measure the free trip at this speed first: it tells where the bottom is.
                return TrialPlan(state.v_low, state.v_high, speed, 0.0, 0.0, 'search')
            tau = self._next_tau(searches, target, speed)
            if tau is None:
                state.protocol = self._best(searches, target)
            else:
                t1 = max(0.0, bottom - tau / 2.0)
                return TrialPlan(
                    state.v_low, state.v_high, speed, round(t1, 4), round(tau, 4), 'search'
                )
        return self._verify_or_finish(state, rng)

    def _coasting_split(self, state: BinState) -> float | None:
        """Return where to split a bin whose slow part needs no burn (None: do not split)."""
        limit = self.window.max_coasting_exit_speed()
        split = math.floor(limit / SPLIT_RESOLUTION) * SPLIT_RESOLUTION
        split = round(split, 6)
        width = self.config.min_bin_width
        if state.v_low + width - 1e-9 <= split <= state.v_high - width + 1e-9:
            return split
        return None

    def _next_tau(self, searches: list[Trial], target: float, speed: float) -> float | None:
        """Return tau (s) for the next search trial, or None when the last one hit the target."""
        burnt = [t for t in searches if t.tau > 0]
        points = [(0.0, self.seen.zero_burn_loss(speed))] + [
            (t.tau, t.energy_removed) for t in burnt if t.energy_removed is not None
        ]
        over = [t.tau for t in burnt if self._too_slow(t)]
        under = [t.tau for t in burnt if self._too_fast(t)]
        if burnt:
            last = burnt[-1]
            if (
                last.caught
                and last.energy_removed is not None
                and abs(last.energy_removed - target) <= self.ENERGY_TOLERANCE
            ):
                return None
            if len(burnt) >= MAX_SEARCH_TRIALS:
                return None  # give up refining; take the best caught so far
        bracket_low = max(under, default=0.0)
        bracket_high = min(over, default=self.TAU_MAX)
        if len(points) < 2:
            guess = self.seen.first_tau(target, speed)
        else:
            guess = _secant(points, target, self.config.correct_model)
        if not bracket_low < guess < bracket_high:
            guess = 0.5 * (bracket_low + bracket_high)
        return float(min(max(guess, 0.001), self.TAU_MAX))

    def _too_fast(self, trial: Trial) -> bool:
        """Tell whether a trial came back with too much energy (too little was removed)."""
        back = trial.energy_back
        return back is not None and (back > self.window.high or self._held_too_fast(trial))

    def _too_slow(self, trial: Trial) -> bool:
        """Tell whether a trial came back with too little energy, or not at all."""
        back = trial.energy_back
        if trial.stuck or (back is not None and back < self.window.low):
            return True
        return self._missed_in_window(trial) and back < self.window.middle

    def _held_too_fast(self, trial: Trial) -> bool:
        return self._missed_in_window(trial) and trial.energy_back >= self.window.middle

    def _missed_in_window(self, trial: Trial) -> bool:
        """
        Tell whether a trial returned inside the window but was not held (``acceptance='settle'``).

        On a plant that is not the model the window's energies are the model's
        promise; a return inside it that feedback does not hold was too fast if it
        lies in the window's upper half, too slow in the lower half.
        """
        back = trial.energy_back
        return (
            self.config.acceptance == 'settle'
            and not trial.caught
            and not trial.stuck
            and back is not None
            and self.window.low <= back <= self.window.high
        )

    def _best(self, searches: list[Trial], target: float) -> tuple[float, float] | None:
        """
        Return the caught burn that removed closest to ``target`` J.

        It has the most margin on both bin edges (the cheapest catch sits at an edge
        of the window).
        """
        caught = [t for t in searches if t.caught and t.tau > 0 and t.energy_removed is not None]
        if not caught:
            return None
        best = min(caught, key=lambda t: abs(t.energy_removed - target))
        return (best.t1, best.tau)

    def _edges(self, state: BinState) -> tuple[float, float]:
        """Return the bin's slow and fast verification speeds (rad/s)."""
        return (
            max(state.v_low + self.config.edge_inset, MIN_VERIFY_SPEED),
            state.v_high - self.config.edge_inset,
        )

    def _verify_or_finish(self, state: BinState, rng: np.random.Generator) -> TrialPlan | None:
        """
        After the search: descend at the fast edge, then check the slow edge.

        The slow edge is checked swinging one way, the fast edge the other, so that
        every bin's protocol has been seen to work in both directions.
        """
        if state.protocol is None:
            state.done = True  # nothing caught: the bin stays uncovered (reported)
            return None
        found = state.protocol
        slow, fast = self._edges(state)
        checks = [t for t in state.trials if t.purpose in ('verify', 'descend')]
        at_fast = [t for t in checks if t.target_speed == fast]
        candidate, chosen = (found, None) if not at_fast else self._descend(at_fast, fast, found)
        if candidate is not None:
            purpose = 'verify' if not at_fast else 'descend'
            return TrialPlan(state.v_low, state.v_high, fast, *candidate, purpose, -1)
        # The cheapest protocol that landed the fast edge, else the search's own if it was
        # caught there; the first of them the slow edge also catches is the bin's.
        candidates = [p for p in dict.fromkeys((chosen, found)) if p is not None]
        for protocol in (
            p for p in candidates if any(t.caught for t in at_fast if (t.t1, t.tau) == p)
        ):
            at_slow = [t for t in checks if t.target_speed == slow and (t.t1, t.tau) == protocol]
            if not at_slow and self.config.correct_model and any(
                t.tau <= protocol[1] and self._too_slow(t)
                for t in checks
                if t.target_speed == slow
            ):
                continue  # a shorter burn already left the slow edge too slow: this one will
            if not at_slow:
                return TrialPlan(state.v_low, state.v_high, slow, *protocol, 'verify', 1)
            if at_slow[0].caught:
                state.protocol = protocol
                state.verified = True
                break
        state.done = True
        return None

    def _descend(self, at_fast: list[Trial], speed: float, found: tuple[float, float]):
        """
        Cost descent at the fast edge: (next (t1, tau) to try, None) or (None, the chosen one).

        Burn time costs R u_max^2 = 900 J/s here, so the cheapest protocol removes no more
        energy than brings the bin's fast edge back just inside the catch window, the
        slow edge then landing higher inside it. A secant on the measured energy removed,
        with the burn kept centred where the search put it (on the bottom, where a second
        of burn removes the most), aims the fast edge's return DESCENT_AIM J below the
        window's top and stops once it lands within DESCENT_BAND of it. The top is
        ``config.descent_reserve`` J below the window's (0 on the model's plant).
        """
        if found[1] == 0.0:
            return None, found  # no burn: nothing to descend
        e_nominal = self.window.exit_energy(speed)
        # J, the highest return accepted
        top = min(self.window.high - self.config.descent_reserve, self.top())
        goal = e_nominal - (top - DESCENT_AIM)  # J to remove at the fast edge
        measured = [t for t in at_fast if t.energy_removed is not None and not t.stuck]
        landed = [t for t in measured if t.caught and e_nominal - t.energy_removed <= top]
        chosen = min(((t.t1, t.tau) for t in landed), key=lambda p: p[1], default=None)
        if any(e_nominal - t.energy_removed >= top - DESCENT_BAND for t in landed):
            return None, chosen
        if len(at_fast) > MAX_DESCENT_TRIALS:
            return None, chosen
        if not measured:
            # Nothing measured at the fast edge yet (its trips got stuck): a secant needs two
            # points, so the search's protocol goes there again (MAX_DESCENT_TRIALS at most).
            return found, None
        points = [(0.0, self.seen.zero_burn_loss(speed))]
        points += [(t.tau, t.energy_removed) for t in measured]
        under = [
            t.tau
            for t in measured
            if e_nominal - t.energy_removed > top or self._held_too_fast(t)
        ]
        over = [t.tau for t in at_fast if self._too_slow(t)]
        over += [t.tau for t in landed]  # landed with room to spare: less burn will do
        bracket_low, bracket_high = max(under, default=0.0), min(over, default=self.TAU_MAX)
        # The plant holds each command for a control period, so a burn lasts whole periods
        # (which ones depends on where the crossing falls between two ticks): tau only
        # matters to about one period, and the secant is kept at least that far inside the bracket.
        step = self.params.control_period
        if chosen is not None and bracket_high - bracket_low <= 1.5 * step:
            return None, chosen
        tau = _secant(points, goal, self.config.correct_model)
        if bracket_high - bracket_low > 2.0 * step:
            tau = min(max(tau, bracket_low + step), bracket_high - step)
        elif not bracket_low < tau < bracket_high:
            tau = 0.5 * (bracket_low + bracket_high)
        centre = found[0] + 0.5 * found[1]
        tau = round(min(max(tau, 0.001), self.TAU_MAX), 4)
        candidate = (round(max(0.0, centre - 0.5 * tau), 4), tau)
        if any((t.t1, t.tau) == candidate for t in at_fast):
            return None, chosen  # the secant has converged onto a tried protocol
        return candidate, None


def _secant(points: list[tuple[float, float]], target: float, wide: bool = False) -> float:
    """
    Return tau (s) where the line through the points nearest ``target`` J reaches it.

    ``wide``: when no pair brackets ``target``, extrapolate from the nearest point
    along the line to the point farthest from it in tau (two burns a period apart
    may remove the same measured energy, and their secant is flat).
    """
    (tau_a, e_a), (tau_b, e_b) = _closest_pair(sorted(points), target, wide)
    return tau_b if e_b == e_a else tau_a + (target - e_a) * (tau_b - tau_a) / (e_b - e_a)


def _closest_pair(points: list[tuple[float, float]], target: float, wide: bool = False):
    """Return the two (tau, removed) points that bracket ``target`` best, for the secant."""
    below = [p for p in points if p[1] <= target]
    above = [p for p in points if p[1] > target]
    if below and above:
        return max(below, key=lambda p: p[1]), min(above, key=lambda p: p[1])
    ranked = sorted(points, key=lambda p: abs(p[1] - target))
    if wide:
        return max(ranked[1:], key=lambda p: abs(p[0] - ranked[0][0])), ranked[0]
    return ranked[1], ranked[0]
