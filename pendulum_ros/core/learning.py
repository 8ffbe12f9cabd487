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
Online learning of feedforward protocols from what the sensor sees.

The paper's continuous exploration (section "Learning timing-triggered
control", Fig. 5), done without resetting the simulation: every trip out of
view is a trial of one (t1, tau) for the velocity bin the pendulum left in.

What the learner may use, and nothing else: the visible samples, the
controllers' commands (it mirrors the feedback law and the feedforward
trigger with the same core code, so it knows both without reading their
topics) and the model's parameters. Never the ground truth.

A trial's outcome, measured:

* e0 -- energy error E - E_upright at the last sample before the crossing;
* e1 -- energy error at the first sample back in view;
* the trip time T (crossing to return) and the burn (t1, tau), known;
* caught -- whether the return sample lies in the feedback region.

Its cost is estimated from those alone (:func:`estimate_trial_cost`): the
energy error is constant while coasting, so only the burn needs a model; we
interpolate e linearly across it. docs/learning.md reports how close that is
to the true cost.

The learner drives the exploration itself: in view it adds or removes energy
with u = +-u_max sign(theta') (cancelling the feedback command, which it can
compute) until the next exit speed hits the planned one, and it writes the
planned (t1, tau) into the trigger's table before that exit. If a trial bleeds
so much energy that the pendulum never comes back into view, the learner
notices that the return is overdue, dead-reckons the state with the model from
the last sighting and the known torques since, pumps energy in phase with the
predicted velocity until the pendulum must come back, and records the trial as
a failure.

Strategies (see docs/learning.md for measurements):

* ``paper`` -- the paper's grid: t1 in 0.2..0.6 s, tau from 0 in 0.05 s steps
  until the pendulum is caught, bin by bin from the slowest.
* ``bisect`` (default) -- uses the problem's structure: a burn of torque u
  removes the work u * (angle swept), most per second at the bottom of the
  swing; so centre the burn on the bottom (time measured from free trips) and
  solve for tau with a secant/bisection on the measured energy removed; then
  descend in cost at the bin's fast edge (the least burn that still brings it
  back inside the catch window) and verify the slow edge with the winner. A
  bin whose slow part needs no burn is first split at the no-burn limit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .controller import FeedforwardTrigger, Firing
from .dynamics import angle_from_upright, energy_error, rk4_step
from .errors import PendulumError
from .feedback import FeedbackController, FeedbackRegion
from .files import atomic_write_text
from .params import PendulumParams
from .protocols import MAX_BOUNDARY_SPEED, Protocol, ProtocolTable
from .sensing import is_visible, Measurement

STATE_FORMAT = 'pendulum_ros/learner_state/1'
STRATEGIES = ('bisect', 'paper')


class LearnerStateError(PendulumError):
    """A learner state file is corrupt or belongs to another configuration."""


@dataclass(frozen=True)
class LearnerConfig:
    """What to learn and how; SI units."""

    v_min: float = 0.0  # rad/s, lowest boundary speed to cover
    v_max: float = 5.0  # rad/s, highest
    bin_width: float = 0.4  # rad/s (the paper's)
    strategy: str = 'bisect'
    seed: int = 0
    energy_margin: float = 0.05  # J kept inside the catch window on both sides
    edge_inset: float = 0.005  # rad/s: verification speeds sit this far inside a bin
    pump_tolerance: float = 0.002  # J: how close the in-view servo gets to its target
    recovery_energy: float = 0.3  # J above upright a recovery pumps to
    overdue_margin: float = 0.5  # s past the expected return before recovering
    max_trip_time: float = 6.0  # s: a trip longer than this is overdue whatever the model says
    min_bin_width: float = 0.05  # rad/s: bins are split no finer than this

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise PendulumError(
                f'strategy {self.strategy!r} is unknown; choose one of {", ".join(STRATEGIES)}'
            )
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == 'strategy':
                continue
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise PendulumError(
                    f"learner setting '{f.name}' must be a finite number, got {value!r}"
                )
        if not 0.0 <= self.v_min < self.v_max:
            raise PendulumError(
                f'learning range must have 0 <= v_min < v_max, got {self.v_min:g}..{self.v_max:g} rad/s'
            )
        if self.bin_width <= 0 or self.min_bin_width <= 0:
            raise PendulumError('bin_width and min_bin_width must be > 0 rad/s')

    def bins(self) -> list[tuple[float, float]]:
        """Bin edges over [v_min, v_max], the last one clipped at v_max."""
        count = max(1, int(math.ceil((self.v_max - self.v_min) / self.bin_width - 1e-9)))
        edges = [min(self.v_min + i * self.bin_width, self.v_max) for i in range(count + 1)]
        return [(round(a, 9), round(b, 9)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


@dataclass(frozen=True)
class TrialPlan:
    """What the next trip out of view should test."""

    v_low: float  # rad/s: the protocol row covers [v_low, v_high)
    v_high: float
    target_speed: float  # rad/s, |theta'_0| the pump aims for
    t1: float  # s
    tau: float  # s
    purpose: str  # "search" or "verify"
    direction: int = 0  # required swing direction of the exit (+1 or -1), 0 for either


@dataclass
class Trial:
    """One trip out of view, as the learner measured it (JSON-ready)."""

    index: int
    purpose: str  # "search", "verify" or "free" (a trip with no planned burn)
    v_low: float
    v_high: float
    boundary_speed: float  # signed theta'_0 at the crossing, rad/s
    target_speed: float  # |theta'_0| the plan aimed for, rad/s (0 for a free trip)
    t1: float
    tau: float
    crossing_time: float  # s
    energy_out: float  # e0, J
    energy_back: float | None = None  # e1, J (None if it never came back by itself)
    return_time: float | None = None  # s
    caught: bool = False
    stuck: bool = False  # overdue: the learner had to bring it back
    recovered: bool = False
    estimated_cost: float | None = None

    @property
    def trip_time(self) -> float | None:
        return None if self.return_time is None else self.return_time - self.crossing_time

    @property
    def energy_removed(self) -> float | None:
        return None if self.energy_back is None else self.energy_out - self.energy_back


def estimate_trial_cost(
    e0: float, e1: float, t1: float, tau: float, trip_time: float, params: PendulumParams
) -> float:
    """
    The paper's cost of one trip, from what the sensor saw (J).

    Coasting keeps the energy error constant: e0 before the burn, e1 after
    it. Across the burn e is taken as linear from e0 to e1, whose square
    integrates to tau (e0^2 + e0 e1 + e1^2) / 3. The burn costs R u_max^2 tau.
    """
    burn = min(tau, max(trip_time - t1, 0.0))
    before = min(t1, trip_time)
    after = max(trip_time - t1 - burn, 0.0)
    energy_term = e0**2 * before + burn * (e0**2 + e0 * e1 + e1**2) / 3.0 + e1**2 * after
    return params.energy_weight * energy_term + params.effort_weight * params.max_torque**2 * burn


class CatchWindow:
    """
    Energy errors at the return that land in the feedback region (J).

    Returning toward upright at the window edge with speed s has
    e = 1/2 m l^2 s^2 + e_edge, where e_edge = E(pi -+ w, 0) - E_upright < 0.
    The region admits 0 < s <= h (its edge speed), so e in (e_edge, e_edge + 1/2 m l^2 h^2].
    """

    def __init__(self, params: PendulumParams, region: FeedbackRegion, margin: float):
        self.params = params
        self.edge = float(energy_error(math.pi + params.visible_half_width, 0.0, params))
        self.low = self.edge + margin
        self.high = self.edge + 0.5 * params.inertia * region.edge_speed**2 - margin

    def exit_energy(self, speed: float) -> float:
        """E0 of a crossing at |theta'_0| = speed (rad/s)."""
        return 0.5 * self.params.inertia * speed**2 + self.edge

    def removal_interval(self, v_low: float, v_high: float) -> tuple[float, float]:
        """Energy a single protocol must remove for the whole bin to return in the window."""
        return (self.exit_energy(v_high) - self.high, self.exit_energy(v_low) - self.low)


# --------------------------------------------------------------------------- strategies


@dataclass
class BinState:
    v_low: float
    v_high: float
    trials: list[Trial] = field(default_factory=list)
    protocol: tuple[float, float] | None = None  # (t1, tau): found by the search, final once done
    verified: bool = False
    done: bool = False
    split_at: float | None = None  # rad/s: a done bin the strategy wants split here


class Strategy:
    """Proposes trials for one bin at a time; pure function of the trials seen."""

    name = 'base'
    verifies = False  # checks bin edges (and so may split a bin whose edges fail)

    def __init__(self, params: PendulumParams, config: LearnerConfig, window: CatchWindow):
        self.params = params
        self.config = config
        self.window = window
        self.free_trips: list[tuple[float, float]] = []  # (|theta'_0|, trip time) of unburnt trips

    def observe_free_trip(self, speed: float, trip_time: float) -> None:
        self.free_trips.append((abs(speed), trip_time))

    def bottom_time(self, speed: float) -> float | None:
        """
        Time from the crossing to the bottom of the swing, from measured free trips.

        An unburnt trip is symmetric about the bottom, so the bottom comes at
        half the trip time; interpolate between the measured speeds.
        """
        trips = sorted(t for t in self.free_trips if t[0] > self.window_speed_floor())
        if not trips:
            return None
        speeds = np.array([s for s, _ in trips])
        halves = np.array([t / 2 for _, t in trips])
        nearest = np.min(np.abs(speeds - speed))
        if nearest > 0.5:
            return None
        return float(np.interp(speed, speeds, halves))

    def window_speed_floor(self) -> float:
        """Speeds below the homoclinic one fall back instead of going round."""
        return math.sqrt(max(0.0, -2.0 * self.window.edge / self.params.inertia))

    def propose(self, state: BinState, rng: np.random.Generator) -> TrialPlan | None:
        raise NotImplementedError

    def record(self, state: BinState, trial: Trial) -> None:
        state.trials.append(trial)


class PaperStrategy(Strategy):
    """
    The paper's exploration: per bin, for each t1 of a grid, tau grows from 0 in
    0.05 s steps until the pendulum is caught (or over-bleeds); the bin's protocol
    is the cheapest caught trial.
    """

    name = 'paper'
    T1_GRID = tuple(round(0.2 + 0.05 * i, 2) for i in range(9))  # s
    TAU_STEP = 0.05  # s
    TAU_MAX = 0.6  # s

    def propose(self, state: BinState, rng: np.random.Generator) -> TrialPlan | None:
        for t1 in self.T1_GRID:
            tried = [t for t in state.trials if t.purpose == 'search' and t.t1 == t1]
            if any(t.caught for t in tried) or any(
                t.stuck or _fell_short(t, self.window) for t in tried
            ):
                continue
            tau = round(len(tried) * self.TAU_STEP, 2)
            if tau > self.TAU_MAX + 1e-9:
                continue
            return TrialPlan(
                state.v_low, state.v_high, _search_speed(state, rng), t1, tau, 'search'
            )
        caught = [t for t in state.trials if t.caught and t.purpose == 'search']
        if caught:
            best = min(caught, key=lambda t: t.estimated_cost)
            state.protocol = (best.t1, best.tau)
        state.done = True
        return None


class BisectStrategy(Strategy):
    """
    Centre the burn on the bottom of the swing and solve for tau on the
    measured energy removed (secant inside a bracket), then descend in cost at
    the bin's fast edge and verify both edges; split a bin whose edges one
    protocol cannot both catch, and a bin whose slow part needs no burn.
    """

    name = 'bisect'
    verifies = True
    TAU_MAX = 1.5  # s
    ENERGY_TOLERANCE = 0.12  # J on the energy removed at the bin's speed

    def propose(self, state: BinState, rng: np.random.Generator) -> TrialPlan | None:
        low, high = self.window.removal_interval(state.v_low, state.v_high)
        target = low + REMOVAL_FRACTION * (high - low)
        searches = [t for t in state.trials if t.purpose == 'search']
        if low <= 0.0:
            # Removing nothing lands the whole bin in the window: no burn (it also costs nothing).
            if not searches:
                return TrialPlan(
                    state.v_low, state.v_high, _search_speed(state, rng), 0.0, 0.0, 'search'
                )
            state.protocol = (0.0, 0.0)
            return self._verify_or_finish(state, rng)
        split = self._no_burn_split(state)
        if split is not None and not state.trials:
            # The bin's slow part comes back into the window with no burn at all:
            # give it a row of its own, where a burn costs R u_max^2 per second for nothing.
            state.split_at = split
            state.done = True
            return None
        if state.protocol is None:
            speed = _search_speed(state, rng)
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

    def no_burn_limit(self) -> float:
        """
        The fastest exit (rad/s) that returns inside the catch window without a burn.

        Coasting keeps the energy, so the return energy is the exit energy.
        """
        return math.sqrt(2.0 * (self.window.high - self.window.edge) / self.params.inertia)

    def _no_burn_split(self, state: BinState) -> float | None:
        """Where to split a bin whose slow part needs no burn (None: do not split)."""
        split = math.floor(self.no_burn_limit() / SPLIT_RESOLUTION) * SPLIT_RESOLUTION
        split = round(split, 6)
        width = self.config.min_bin_width
        if state.v_low + width - 1e-9 <= split <= state.v_high - width + 1e-9:
            return split
        return None

    def _next_tau(self, searches: list[Trial], target: float, speed: float) -> float | None:
        """Tau for the next search trial, or None when the last one hit the target."""
        burnt = [t for t in searches if t.tau > 0]
        points = [(0.0, 0.0)] + [
            (t.tau, t.energy_removed) for t in burnt if t.energy_removed is not None
        ]
        over = [
            t.tau
            for t in burnt
            if t.stuck or (t.energy_back is not None and t.energy_back < self.window.low)
        ]
        under = [
            t.tau for t in burnt if t.energy_back is not None and t.energy_back > self.window.high
        ]
        if burnt:
            last = burnt[-1]
            if (
                last.caught
                and last.energy_removed is not None
                and abs(last.energy_removed - target) <= self.ENERGY_TOLERANCE
            ):
                return None
            if len(burnt) >= 8:
                return None  # give up refining; take the best caught so far
        bracket_low = max(under, default=0.0)
        bracket_high = min(over, default=self.TAU_MAX)
        if len(points) < 2:
            # Work = torque x angle: remove `target` J by sweeping target/u_max rad at the
            # bottom, where the pendulum is fastest (its speed there follows from e0).
            e0 = self.window.exit_energy(speed)
            bottom_speed = math.sqrt(
                2.0 * (e0 + 2.0 * self.params.upright_energy) / self.params.inertia
            )
            guess = target / self.params.max_torque / bottom_speed
        else:
            guess = _secant(points, target)
        if not bracket_low < guess < bracket_high:
            guess = 0.5 * (bracket_low + bracket_high)
        return float(min(max(guess, 0.001), self.TAU_MAX))

    def _best(self, searches: list[Trial], target: float) -> tuple[float, float] | None:
        """
        The caught burn that removed closest to ``target`` J: the one with most margin
        on both bin edges (the cheapest catch sits at an edge of the window).
        """
        caught = [t for t in searches if t.caught and t.tau > 0 and t.energy_removed is not None]
        if not caught:
            return None
        best = min(caught, key=lambda t: abs(t.energy_removed - target))
        return (best.t1, best.tau)

    def _edges(self, state: BinState) -> tuple[float, float]:
        """The bin's slow and fast verification speeds (rad/s)."""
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
        window's top and stops once it lands within DESCENT_BAND of it.
        """
        if found[1] == 0.0:
            return None, found  # no burn: nothing to descend
        e_nominal = self.window.exit_energy(speed)
        goal = e_nominal - (self.window.high - DESCENT_AIM)  # J to remove at the fast edge
        measured = [t for t in at_fast if t.energy_removed is not None and not t.stuck]
        landed = [
            t for t in measured if t.caught and e_nominal - t.energy_removed <= self.window.high
        ]
        chosen = min(((t.t1, t.tau) for t in landed), key=lambda p: p[1], default=None)
        if any(e_nominal - t.energy_removed >= self.window.high - DESCENT_BAND for t in landed):
            return None, chosen
        if len(at_fast) > MAX_DESCENT_TRIALS:
            return None, chosen
        points = [(0.0, 0.0)] + [(t.tau, t.energy_removed) for t in measured]
        under = [t.tau for t in measured if e_nominal - t.energy_removed > self.window.high]
        over = [
            t.tau
            for t in at_fast
            if t.stuck or (t.energy_back is not None and t.energy_back < self.window.low)
        ]
        over += [t.tau for t in landed]  # landed with room to spare: less burn will do
        bracket_low, bracket_high = max(under, default=0.0), min(over, default=self.TAU_MAX)
        # The plant holds each command for a control period, so a burn lasts whole periods
        # (which ones depends on where the crossing falls between two ticks): tau only
        # matters to about one period, and the secant is kept at least that far inside the bracket.
        step = self.params.control_period
        if chosen is not None and bracket_high - bracket_low <= 1.5 * step:
            return None, chosen
        tau = _secant(points, goal)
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


#: A verification burns only for exits within this much of its target speed: a pass
#: that leaves slower (the pump could not reach the target in one pass) is a free trip,
#: not a check of the bin's edge. Exits slower than MIN_VERIFY_SPEED are hard to aim at
#: from upright (the pendulum falls off the top faster), so a bin's slow edge is checked there.
VERIFY_WINDOW = 0.01  # rad/s
MIN_VERIFY_SPEED = 0.15  # rad/s
#: A plan whose exit speed the pump has missed this many times in a row is given up
#: (the bin stays unverified and is reported so) rather than tried forever.
MAX_FREE_TRIPS_PER_PLAN = 40
#: Cost descent at a bin's fast edge (BisectStrategy._descend): aim the return this far
#: below the catch window's top (J), accept a return within DESCENT_BAND of the top, and
#: try at most MAX_DESCENT_TRIALS protocols there besides the search's own.
DESCENT_AIM = 0.01  # J
DESCENT_BAND = 0.03  # J
MAX_DESCENT_TRIALS = 4
#: A bin whose slow part needs no burn is split at the no-burn limit rounded down to this.
SPLIT_RESOLUTION = 0.01  # rad/s


def _burn_range(plan: TrialPlan) -> tuple[float, float]:
    """Exit speeds (rad/s) for which the working table fires the plan's (t1, tau)."""
    if plan.purpose in ('verify', 'descend'):
        return (
            max(plan.v_low, plan.target_speed - VERIFY_WINDOW),
            min(plan.v_high, plan.target_speed + VERIFY_WINDOW),
        )
    return (plan.v_low, plan.v_high)


def _search_speed(state: BinState, rng: np.random.Generator) -> float:
    """A speed in the middle half of the bin, drawn from the seeded generator."""
    width = state.v_high - state.v_low
    return float(max(state.v_low + width * rng.uniform(0.25, 0.75), 0.05))


def _fell_short(trial: Trial, window: CatchWindow) -> bool:
    return trial.energy_back is not None and trial.energy_back < window.low and trial.tau > 0


def _secant(points: list[tuple[float, float]], target: float) -> float:
    """Tau (s) at which the line through the two points nearest ``target`` removes ``target`` J."""
    (tau_a, e_a), (tau_b, e_b) = _closest_pair(sorted(points), target)
    return tau_b if e_b == e_a else tau_a + (target - e_a) * (tau_b - tau_a) / (e_b - e_a)


def _closest_pair(points: list[tuple[float, float]], target: float):
    """The two (tau, removed) points that bracket ``target`` best, for the secant."""
    below = [p for p in points if p[1] <= target]
    above = [p for p in points if p[1] > target]
    if below and above:
        return max(below, key=lambda p: p[1]), min(above, key=lambda p: p[1])
    ranked = sorted(points, key=lambda p: abs(p[1] - target))
    return ranked[1], ranked[0]


class OverBleedFirstStrategy(BisectStrategy):
    """
    Test-only: the first trial of each bin burns far too long (the pendulum is
    then lost out of view and must be recovered); afterwards plain ``bisect``.
    """

    name = 'bisect'
    OVERBLEED = (0.1, 0.8)  # s: t1, tau (bleeds ~ all the energy of a 2-2.4 rad/s exit)

    def propose(self, state: BinState, rng: np.random.Generator) -> TrialPlan | None:
        if not state.trials:
            t1, tau = self.OVERBLEED
            return TrialPlan(
                state.v_low, state.v_high, 0.5 * (state.v_low + state.v_high), t1, tau, 'search'
            )
        return super().propose(state, rng)


#: Where in its feasible interval the bisect strategy aims the energy removed (0: as
#: little as lands the bin's fast edge in the window, 1: as much as the slow edge
#: survives). Burning dominates the cost (R u_max^2 = 900 J/s), so less is cheaper --
#: measured 0.25 halves the excess over the bin optimum below 2.8 rad/s -- but above
#: 3.6 rad/s the interval is a few tenths of a J wide and 0.25 left protocols that miss
#: a bin edge by the exact evaluator; 0.5 missed none (docs/learning.md).
REMOVAL_FRACTION = 0.5

STRATEGY_CLASSES = {'bisect': BisectStrategy, 'paper': PaperStrategy}


# --------------------------------------------------------------------------- the learner


@dataclass
class _Trip:
    """A trip out of view in progress."""

    firing: Firing
    exit_sample: Measurement
    energy_out: float
    plan: TrialPlan | None
    deadline_ns: int
    recovery_from_ns: int | None = None  # when the recovery was planned (it is a function of this)


class OnlineLearner:
    """
    The learner as a state machine: samples in; its command and the table out.

    Per control step the caller (the reference learning session, or the
    learner node) calls :meth:`on_sample` when there is a sample, then reads
    :meth:`command_at`; out of view it calls :meth:`on_time` at the times
    :meth:`next_wakeup_ns` names. :attr:`table` is what the feedforward trigger
    must use; :attr:`table_version` grows each time it changes. The learner's
    command is relative: in view it adds u_pump - u_feedback so that the plant's
    saturated sum is the pump torque.
    """

    def __init__(
        self,
        params: PendulumParams,
        config: LearnerConfig,
        region: FeedbackRegion | None = None,
        strategy: Strategy | None = None,
    ):
        self.params = params
        self.config = config
        self.region = region or FeedbackRegion.for_params(params)
        self.window = CatchWindow(params, self.region, config.energy_margin)
        self.feedback = FeedbackController(params, self.region)
        self.strategy = strategy or STRATEGY_CLASSES[config.strategy](params, config, self.window)
        self.bins = [BinState(a, b) for a, b in config.bins()]
        self.trials: list[Trial] = []
        self.abandoned: list[int] = []  # trial counts at which a plan was given up
        self.plan: TrialPlan | None = None
        self.table = self._table_for(None)
        self.table_version = 0
        self.trigger = FeedforwardTrigger(params, self.table)  # mirror of the feedforward node
        self.trip: _Trip | None = None
        self.recovery: list[tuple[int, float]] = []  # (t_ns, torque) switch points, out of view
        self.command = 0.0  # N m, held by the plant between messages
        self.pump_direction = 1
        self._last_sample: Measurement | None = None
        self.state_version = 0  # grows whenever state_document() changes: a node saves then
        self._advance_plan()

    # ------------------------------------------------------------- public API

    @property
    def finished(self) -> bool:
        return self.plan is None and self.trip is None

    def on_sample(self, m: Measurement) -> float:
        """Process a visible sample; returns the learner's new command (N m)."""
        # The mirror trigger sees the sample with the table the feedforward node
        # has now; a table changed by this sample applies from the next one.
        firing = self.trigger.on_sample(m).fired
        if self.trip is not None:
            self._close_trip(m)
        self.recovery = []
        if firing is not None:
            self._open_trip(m, firing)
            self.command = 0.0  # the trigger's exit estimate assumes no torque on this step
        else:
            self.command = self._pump(m)
        self._last_sample = m
        return self.command

    def on_time(self, t_ns: int) -> float:
        """Out of view: check whether the pendulum is overdue; returns the command."""
        if self.trip is not None and not self.recovery and t_ns >= self.trip.deadline_ns:
            self._start_recovery(t_ns)
        self.command = self.command_at(t_ns)
        return self.command

    def command_at(self, t_ns: int) -> float:
        """The learner's command in force at ``t_ns`` (N m)."""
        if self.recovery:
            torque = 0.0
            for switch, value in self.recovery:
                if switch <= t_ns:
                    torque = value
            return torque
        return self.command

    def next_wakeup_ns(self, t_ns: int) -> int | None:
        """Earliest time after ``t_ns`` the learner acts without a sample (lookahead)."""
        candidates = [s for s, _ in self.recovery if s > t_ns]
        if self.trip is not None and not self.recovery and self.trip.deadline_ns > t_ns:
            candidates.append(self.trip.deadline_ns)
        return min(candidates) if candidates else None

    def learned_table(self) -> ProtocolTable:
        """One row per bin with its learned protocol (uncovered bins left out)."""
        rows = []
        for state in self.bins:
            if state.protocol is not None:
                t1, tau = state.protocol
                rows.append((state.v_low, state.v_high, t1, tau))
        return _named_table(
            rows, f'learned online ({self.config.strategy}, seed {self.config.seed})'
        )

    def minimal_table(self) -> ProtocolTable:
        """Adjacent bins whose protocols are equal merged (the no-burn bins become one U0)."""
        rows: list[list[float]] = []
        for state in self.bins:
            if state.protocol is None:
                continue
            t1, tau = state.protocol
            previous = rows[-1] if rows else None
            adjacent = previous is not None and previous[1] == state.v_low
            same = previous is not None and (
                previous[3] == tau == 0.0 or (previous[2], previous[3]) == (t1, tau)
            )
            if adjacent and same:
                previous[1] = state.v_high
            else:
                rows.append([state.v_low, state.v_high, 0.0 if tau == 0.0 else t1, tau])
        return _named_table(
            [tuple(r) for r in rows],
            f'learned online ({self.config.strategy}, seed {self.config.seed}), merged',
        )

    def summary(self) -> dict[str, Any]:
        designed = [t for t in self.trials if t.purpose != 'free']
        return {
            'strategy': self.config.strategy,
            'seed': self.config.seed,
            'range': [self.config.v_min, self.config.v_max],
            'trials': len(designed),
            'trips': len(self.trials),
            'failed': sum(1 for t in designed if not t.caught),
            'stuck': sum(1 for t in self.trials if t.stuck),
            'recovered': sum(1 for t in self.trials if t.recovered),
            'bins_covered': sum(1 for b in self.bins if b.protocol is not None),
            'bins_unverified': sum(
                1
                for b in self.bins
                if self.strategy.verifies and b.protocol is not None and not b.verified
            ),
            'plans_given_up': len(self.abandoned),
            'bins': len(self.bins),
            'complete': all(b.protocol is not None for b in self.bins),
        }

    # ------------------------------------------------------------- persistence

    def state_document(self) -> dict[str, Any]:
        """
        Everything a restarted learner needs: every trial, and the trip out of view in
        progress (its exit sample and firing, and when its recovery was planned), from
        which the deadline and the recovery are recomputed exactly.
        """
        trip = None
        if self.trip is not None:
            m = self.trip.exit_sample
            trip = {
                'exit_sample': {'t_ns': m.t_ns, 'theta': m.theta, 'omega': m.omega},
                'firing': asdict(self.trip.firing),
                'recovery_from_ns': self.trip.recovery_from_ns,
            }
        return {
            'format': STATE_FORMAT,
            'params': self.params.to_dict(),
            'config': asdict(self.config),
            'trials': [asdict(t) for t in self.trials],
            'trip': trip,
        }

    def save(self, path: str | Path) -> None:
        """Write :meth:`state_document`, atomically (JSON)."""
        atomic_write_text(path, json.dumps(self.state_document(), indent=1) + '\n')

    @classmethod
    def resume(
        cls,
        path: str | Path,
        params: PendulumParams,
        config: LearnerConfig,
        strategy: Strategy | None = None,
    ) -> 'OnlineLearner':
        """A learner that continues from a state file (refused if corrupt or mismatched)."""
        path = Path(path)
        try:
            document = json.loads(path.read_text())
        except OSError as error:
            raise LearnerStateError(
                f'{path}: cannot read learner state ({error.strerror})'
            ) from None
        except json.JSONDecodeError as error:
            raise LearnerStateError(
                f'{path}: corrupt learner state, not JSON ({error.msg} at line {error.lineno})'
            ) from None
        return cls.from_document(document, params, config, strategy, origin=str(path))

    @classmethod
    def from_document(
        cls,
        document: Any,
        params: PendulumParams,
        config: LearnerConfig,
        strategy: Strategy | None = None,
        origin: str = 'learner state',
    ) -> 'OnlineLearner':
        """A learner that continues from a :meth:`state_document` (``origin`` names it in errors)."""
        if not isinstance(document, dict) or document.get('format') != STATE_FORMAT:
            raise LearnerStateError(
                f'{origin}: not a learner state file (format must be {STATE_FORMAT!r})'
            )
        if document.get('params') != params.to_dict():
            raise LearnerStateError(
                f'{origin}: learner state was made with other physical parameters; refusing to mix'
            )
        if document.get('config') != asdict(config):
            raise LearnerStateError(
                f'{origin}: learner state was made with another learner configuration; refusing to mix'
            )
        learner = cls(params, config, strategy=strategy)
        try:
            trials = [Trial(**t) for t in document['trials']]
        except (KeyError, TypeError) as error:
            raise LearnerStateError(f'{origin}: corrupt trial record ({error})') from None
        trip = document.get('trip')  # absent in files written before trips were kept
        try:
            if trip is not None:
                sample = trip['exit_sample']
                exit_sample = Measurement(
                    int(sample['t_ns']), float(sample['theta']), float(sample['omega'])
                )
                firing = Firing(**trip['firing'])
                recovery_from = trip['recovery_from_ns']
                recovery_from = None if recovery_from is None else int(recovery_from)
        except (KeyError, TypeError, ValueError) as error:
            raise LearnerStateError(
                f'{origin}: corrupt record of the trip in progress ({error})'
            ) from None
        for trial in trials:
            learner._record(trial)
        if trip is not None:  # the same trip, deadline and recovery as before the restart
            learner.trigger.firing = firing
            learner._open_trip(exit_sample, firing)
            learner._last_sample = exit_sample
            if recovery_from is not None:
                learner._start_recovery(recovery_from)
        learner.state_version = 0
        return learner

    # ------------------------------------------------------------- internals

    def _rng(self) -> np.random.Generator:
        # One generator per trial index: a resumed learner draws what the original would have.
        return np.random.default_rng([self.config.seed, len(self.trials)])

    def _advance_plan(self) -> None:
        """Choose the next trial (or none when every bin is done) and its table."""
        plan = None
        while plan is None:
            state = next((b for b in self.bins if not b.done), None)
            if state is None:
                break
            plan = self.strategy.propose(state, self._rng())
            if plan is None:
                self._maybe_split(state)
        self.plan = plan
        # When every bin is done the trigger gets the learned (merged) table: it is
        # what the session produced, and it catches whatever the last trial left.
        table = self._table_for(plan) if plan is not None else self.minimal_table()
        if table != self.table:
            self.table = table
            self.table_version += 1
            self.trigger.set_table(table)

    def _maybe_split(self, state: BinState) -> None:
        """
        Split a finished bin where its strategy asks, or, if its verification failed, into
        two halves (not finer than ``min_bin_width``).
        """
        if not state.done:
            return
        if state.split_at is not None:
            middle = state.split_at
        elif self.strategy.verifies and not state.verified and state.protocol is not None:
            if state.v_high - state.v_low < 2 * self.config.min_bin_width - 1e-9:
                return
            middle = round(0.5 * (state.v_low + state.v_high), 6)
        else:
            return
        index = self.bins.index(state)
        self.bins[index:index + 1] = [
            BinState(state.v_low, middle),
            BinState(middle, state.v_high),
        ]

    def _table_for(self, plan: TrialPlan | None) -> ProtocolTable:
        """
        No burn everywhere except the plan's row (kept even when tau = 0, so that
        the firing, and the trial, carry the planned t1).
        """
        top = MAX_BOUNDARY_SPEED
        rows = []
        if plan is None:
            # Done (or not started): the learned rows, no burn elsewhere -- a pendulum still
            # swinging after the last trial is then caught by what was learned.
            edge = 0.0
            for state in self.bins:
                if state.protocol is None:
                    continue
                if state.v_low > edge:
                    rows.append((edge, state.v_low, 0.0, 0.0))
                rows.append((state.v_low, state.v_high, *state.protocol))
                edge = state.v_high
            rows.append((edge, top, 0.0, 0.0))
        else:
            low, high = _burn_range(plan)
            if low > 0:
                rows.append((0.0, low, 0.0, 0.0))
            rows.append((low, high, plan.t1, plan.tau))
            rows.append((high, top, 0.0, 0.0))
        return _named_table(rows, 'learner working table')

    def _open_trip(self, m: Measurement, firing: Firing) -> None:
        plan = self.plan
        low, high = _burn_range(plan) if plan is not None else (0.0, 0.0)
        if plan is not None and not (
            low <= firing.boundary_speed < high and plan.direction in (0, firing.direction)
        ):
            plan = None  # left at another speed or the other way than planned: a free trip
        # Overdue = no sample by the dead-reckoned return (or, if the model says it
        # cannot return, by the end of the burn) plus a margin, capped by max_trip_time.
        expected = self._expected_trip_ns(m, firing)
        if expected is None:
            expected = max(firing.burn_end_ns - firing.crossing_time_ns, 0)
        expected = min(expected, int(self.config.max_trip_time * 1e9))
        deadline = (
            firing.crossing_time_ns + expected + int(round(self.config.overdue_margin * 1e9))
        )
        self.trip = _Trip(
            firing, m, float(energy_error(m.theta, m.omega, self.params)), plan, deadline
        )
        self.state_version += 1

    def _expected_trip_ns(self, m: Measurement, firing: Firing) -> int | None:
        """Dead-reckoned return time from the exit sample (None if it cannot return)."""
        theta, omega = m.theta, m.omega
        dt_ns = self.params.control_period_ns
        t_ns = m.t_ns
        limit = m.t_ns + int(self.config.max_trip_time * 1e9)
        left = False
        while t_ns < limit:
            torque = firing.torque if firing.burn_start_ns <= t_ns < firing.burn_end_ns else 0.0
            theta, omega = rk4_step(theta, omega, torque, self.params)
            t_ns += dt_ns
            visible = is_visible(theta, self.params)
            if left and visible:
                return t_ns - firing.crossing_time_ns
            left |= not visible
            if (
                t_ns >= firing.burn_end_ns
                and left
                and energy_error(theta, omega, self.params) < self.window.edge
            ):
                return None  # too little energy left to reach the window ever again
        return None

    def _close_trip(self, m: Measurement) -> None:
        trip = self.trip
        self.trip = None
        # A recovery planned at this very tick (a wake-up answered just before the
        # sample, as the node graph does) never applied a torque: not a recovery.
        recovered = bool(self.recovery) and self.recovery[0][0] < m.t_ns
        e1 = None if recovered else float(energy_error(m.theta, m.omega, self.params))
        caught = (not recovered) and self.feedback.in_region(m.theta, m.omega)
        firing = trip.firing
        purpose = trip.plan.purpose if trip.plan is not None else 'free'
        trial = Trial(
            index=len(self.trials),
            purpose=purpose,
            v_low=trip.plan.v_low if trip.plan else 0.0,
            v_high=trip.plan.v_high if trip.plan else 0.0,
            boundary_speed=firing.direction * firing.boundary_speed,
            target_speed=trip.plan.target_speed if trip.plan else 0.0,
            t1=firing.t1,
            tau=firing.tau,
            crossing_time=firing.crossing_time_ns * 1e-9,
            energy_out=trip.energy_out,
            energy_back=e1,
            return_time=m.t_ns * 1e-9,
            caught=bool(caught),
            stuck=recovered,
            recovered=recovered,
        )
        if e1 is not None:
            trial.estimated_cost = estimate_trial_cost(
                trial.energy_out, e1, trial.t1, trial.tau, trial.trip_time, self.params
            )
        self._record(trial)

    def _record(self, trial: Trial) -> None:
        """Store a trial, tell the strategy, and plan the next one."""
        self.trials.append(trial)
        self.state_version += 1
        if trial.tau == 0.0 and trial.energy_back is not None and not trial.stuck:
            self.strategy.observe_free_trip(trial.boundary_speed, trial.trip_time)
        if trial.purpose != 'free':
            for state in self.bins:
                if state.v_low == trial.v_low and state.v_high == trial.v_high:
                    self.strategy.record(state, trial)
                    break
        elif self.plan is not None and self._free_trips_in_a_row() >= MAX_FREE_TRIPS_PER_PLAN:
            # The pump keeps missing this plan's exit speed: give the plan up. Derived
            # from the stored trials alone, so a resumed learner does the same.
            for state in self.bins:
                if (state.v_low, state.v_high) == (self.plan.v_low, self.plan.v_high):
                    state.done = True
            self.abandoned.append(len(self.trials))
        self._advance_plan()

    def _free_trips_in_a_row(self) -> int:
        """Free trips since the last planned trial (or the last plan given up)."""
        count = 0
        start = self.abandoned[-1] if self.abandoned else 0
        for trial in reversed(self.trials[start:]):
            if trial.purpose != 'free':
                break
            count += 1
        return count

    def _pump(self, m: Measurement) -> float:
        """
        In view: steer the energy toward the plan's exit energy; returns the relative command.

        The energy at the exit is the energy now plus the work u * (angle) still
        done before the edge. Energy is added at once; it is removed as late as
        possible, on the last stretch before the edge, where the pendulum moves
        fastest -- braking near the top could stall it (u_max = 3 N m beats
        gravity everywhere in the window, so late braking never does).
        """
        feedback_command = self.feedback.command(m.theta, m.omega)
        if self.plan is None:
            return 0.0  # done: leave the pendulum to feedback
        target = self.window.exit_energy(self.plan.target_speed)
        work = target - float(energy_error(m.theta, m.omega, self.params))
        u_max = self.params.max_torque
        step_angle = abs(m.omega) * self.params.control_period  # rad swept this step
        offset = angle_from_upright(m.theta)
        direction = self.plan.direction
        if direction and self.feedback.in_region(m.theta, m.omega) and m.omega * direction <= 0.05:
            # The plan wants the other swing direction: let feedback bring the pendulum
            # near upright, then push off the planned way.
            if abs(offset) < 0.05 and abs(m.omega) < 0.1:
                return direction * u_max - feedback_command
            return 0.0
        if abs(m.omega) < 0.05 and (work > 0.0 or abs(offset) < 0.1):
            # Nearly at rest (held by feedback): push off -- the planned way when
            # near the top, else toward the far edge, where there is room to gain energy.
            # Near the top it pushes even when the planned exit has less energy than
            # resting upright (a slow exit, below the homoclinic speed): upright is an
            # equilibrium, and waiting for it to tip over by itself took minutes.
            push = (direction or 1) if abs(offset) < 0.1 else -math.copysign(1.0, offset)
            pump = push * u_max
        elif abs(work) <= self.config.pump_tolerance or m.omega == 0.0:
            pump = 0.0
        elif work > 0.0:
            pump = math.copysign(min(u_max, work / step_angle), m.omega)
        else:
            ahead = self.params.visible_half_width - offset * math.copysign(1.0, m.omega)
            if u_max * (ahead - step_angle) <= -work:
                pump = -math.copysign(min(u_max, -work / step_angle), m.omega)
            else:
                pump = 0.0
        theta_next, _ = rk4_step(m.theta, m.omega, pump, self.params)
        if not is_visible(theta_next, self.params):
            pump = (
                0.0  # never push it across the edge: the trigger's exit estimate assumes no torque
            )
        return pump - feedback_command

    def _start_recovery(self, t_ns: int) -> None:
        """Dead-reckon from the last sighting and plan energy pumping in phase with theta'."""
        trip = self.trip
        firing = trip.firing
        theta, omega = trip.exit_sample.theta, trip.exit_sample.omega
        dt_ns = self.params.control_period_ns
        k_ns = trip.exit_sample.t_ns
        while k_ns < t_ns:  # the torques since the last sample are all known: the burn only
            torque = firing.torque if firing.burn_start_ns <= k_ns < firing.burn_end_ns else 0.0
            theta, omega = rk4_step(theta, omega, torque, self.params)
            k_ns += dt_ns
        target = self.config.recovery_energy
        schedule: list[tuple[int, float]] = []
        current = None
        limit = k_ns + int(20.0 * 1e9)
        while k_ns < limit and float(energy_error(theta, omega, self.params)) < target:
            torque = (
                math.copysign(self.params.max_torque, omega)
                if omega != 0
                else self.params.max_torque
            )
            if torque != current:
                schedule.append((k_ns, torque))
                current = torque
            theta, omega = rk4_step(theta, omega, torque, self.params)
            k_ns += dt_ns
        schedule.append((k_ns, 0.0))
        self.recovery = schedule
        trip.recovery_from_ns = t_ns
        self.state_version += 1


def _named_table(rows, source: str) -> ProtocolTable:
    protocols = tuple(
        Protocol(f'U{i}', float(a), float(b), float(t1), float(tau))
        for i, (a, b, t1, tau) in enumerate(rows)
    )
    return ProtocolTable(protocols, source=source)
