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
The online learner as a state machine: samples in; its command and the trigger's table out.

What the learner may use, and nothing else: the visible samples, the controllers'
commands (it mirrors the feedback law and the feedforward trigger with the same
core code, so it knows both without reading their topics) and the model's
parameters. Never the ground truth.

Every trip out of view is a trial of one (t1, tau) for the velocity bin the
pendulum left in. In view the learner pumps energy (:mod:`.pump`) until the next
exit speed is the planned one, and it writes the planned (t1, tau) into the
trigger's table (:mod:`.tables`) before that exit. A trip that never comes back
is recovered (:mod:`.recovery`) and recorded as a failure. Its state is kept in
a file (:mod:`.state_file`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .acceptance import Judging, REFIRE_GAP_NS, seen_floor, too_slow_without_burn
from .bins import retire_below_floor, split_finished_bin
from .catch_window import CatchWindow
from .config import LearnerConfig
from .meter import floor_rule, TrialMeter
from .pump import BRAKE_RESERVE, latency_pump
from .recovery import boost_schedule, recovery_schedule, Trip, trip_deadline_ns
from .state_file import (
    parse_state_document,
    read_state_file,
    state_document,
    StoredTrip,
    write_state_file,
)
from .strategies import strategy_class
from .tables import burn_range, learned_table, merged_table, working_table
from .trials import BinState, estimate_trial_cost, free_trips_in_a_row, Trial, TrialPlan
from ..controller import FeedforwardTrigger, Firing
from ..dynamics import energy_error
from ..estimator import EstimatorSettings
from ..feedback import FeedbackController, FeedbackRegion
from ..params import PendulumParams
from ..protocols import ProtocolTable
from ..sensing import Measurement

#: A plan whose exit speed the pump has missed this many times in a row is given up
#: (the bin stays unverified and is reported so) rather than tried forever.
MAX_FREE_TRIPS_PER_PLAN = 40


class OnlineLearner:
    """
    The learner as a state machine: samples in; its command and the table out.

    Per control step the caller (the reference learning session, or the
    learner node) calls :meth:`on_sample` when there is a sample, then reads
    :meth:`command_at`; out of view it calls :meth:`on_time` at the times
    :meth:`next_wakeup_ns` names. :attr:`table` is what the feedforward trigger
    must use; :attr:`table_version` grows each time it changes. The learner's
    command is relative: in view it adds u_pump - u_feedback so that the plant's
    saturated sum is the pump torque. The strategy is the one ``config.strategy``
    names.
    """

    def __init__(
        self, params: PendulumParams, config: LearnerConfig, region: FeedbackRegion | None = None,
        settings: EstimatorSettings | None = None,
    ):  # fmt: skip
        self.params = params
        self.config = config
        self.region = region or FeedbackRegion.for_params(params)
        self.window = CatchWindow(params, self.region, config.energy_margin)
        self.feedback = FeedbackController(params, self.region)
        self.strategy = strategy_class(config.strategy)(params, config, self.window)
        self.bins = [BinState(a, b) for a, b in config.bins()]
        self.trials: list[Trial] = []
        self.abandoned: list[int] = []  # trial counts at which a plan was given up
        self.plan: TrialPlan | None = None
        self.table = working_table(None, self.bins)
        self.table_version = 0
        # Mirror of the feedforward node (its estimator settings; default the paper's rule).
        self.trigger = FeedforwardTrigger(params, self.table, settings, self.region)
        self.meter = TrialMeter.for_settings(params, settings, self.region)  # noisy: own estimate
        self.trip: Trip | None = None
        self.recovery: list[tuple[int, float]] = []  # (t_ns, torque) switch points, out of view
        self.command = 0.0  # N m, held by the plant between messages
        self.pump_torque = 0.0  # N m, the pump's absolute torque last commanded
        self.state_version = 0  # grows whenever state_document() changes: a node saves then
        self.judging: Judging | None = None  # a returned trial waiting to be seen held
        self.floor = 0.0  # rad/s: no exit at or below this speed is caught (seen)
        self._advance_plan()

    # ------------------------------------------------------------- public API

    @property
    def finished(self) -> bool:
        """Tell whether every bin is done and no trip is out of view."""
        return self.plan is None and self.trip is None and self.judging is None

    def on_sample(self, m: Measurement, now_ns: int | None = None) -> float:
        """Process a visible sample at ``now_ns`` (default its stamp); return the command (N m)."""
        raw = (m.theta, m.omega)
        lead_ns = 0 if now_ns is None else now_ns - m.t_ns
        burn = self.trigger.firing  # in force before this sample
        # The mirror trigger sees the sample with the table the feedforward node
        # has now; a table changed by this sample applies from the next one.
        firing = self.trigger.on_sample(m).fired
        estimator = self.trigger.estimator
        feedback_command = None
        if estimator is not None and estimator.estimate is not None:
            feedback_command = self.feedback.command(*estimator.feedback_state(m))
            m = Measurement(m.t_ns, estimator.estimate.theta, estimator.estimate.omega)
        if self.meter is not None:
            m = self.meter.update(Measurement(m.t_ns, *raw), burn)
            firing = self.meter.exit_only(firing, m)
        if estimator is not None and self.trip is not None and (
            m.t_ns - self.trip.exit_sample.t_ns < REFIRE_GAP_NS
        ):
            # The passage trigger fires on several samples near the edge, each
            # replacing the last: a sample this soon is the same exit, not a return.
            self.trip = None
            self.state_version += 1
        # A catch being judged that left view again (or never settled) is not one.
        judged_away = self.judging is not None and firing is not None
        if self.trip is not None:
            self._close_trip(m)
        elif self.judging is not None:
            self._judge(m, left_view=firing is not None)
        self.recovery = []
        if firing is not None:
            self._open_trip(m, firing, free=judged_away)
            self.command = 0.0  # the trigger's exit estimate assumes no torque on this step
        elif self.judging is not None:
            self.command = 0.0  # feedback alone: is it held?
        else:
            reserve = BRAKE_RESERVE if self.config.distrust_model else 1.0
            self.command, self.pump_torque = latency_pump(
                m, self.plan, self.feedback, self.window, self.params, self.config.pump_tolerance,
                reserve, feedback_command, lead_ns, self.pump_torque,
            )  # fmt: skip
        if self.meter is not None:
            self.meter.hold(feedback_command or 0.0, self.command)
        return self.command

    def on_time(self, t_ns: int) -> float:
        """Out of view: check whether the pendulum is overdue; return the command (N m)."""
        if self.trip is not None and not self.recovery and t_ns >= self.trip.deadline_ns:
            self._start_recovery(t_ns)
        self.command = self.command_at(t_ns)
        return self.command

    def command_at(self, t_ns: int) -> float:
        """Return the learner's command in force at ``t_ns`` (N m)."""
        schedule = self.recovery or (self.trip.boost if self.trip is not None else [])
        if schedule:
            torque = 0.0 if self.recovery else self.command
            for switch, value in schedule:
                if switch <= t_ns:
                    torque = value
            return torque
        return self.command

    def next_wakeup_ns(self, t_ns: int) -> int | None:
        """Return the earliest time after ``t_ns`` the learner acts without a sample."""
        schedule = self.recovery or (self.trip.boost if self.trip is not None else [])
        candidates = [s for s, _ in schedule if s > t_ns]
        if self.trip is not None and not self.recovery and self.trip.deadline_ns > t_ns:
            candidates.append(self.trip.deadline_ns)
        return min(candidates) if candidates else None

    def learned_table(self) -> ProtocolTable:
        """Return one row per bin with its learned protocol (uncovered bins left out)."""
        return learned_table(self.bins, self._label())

    def minimal_table(self) -> ProtocolTable:
        """Return the learned table, adjacent equal protocols merged (no-burn bins: one U0)."""
        return merged_table(self.bins, f'{self._label()}, merged')

    def summary(self) -> dict[str, Any]:
        """Return the session's counts: trials, failures, recoveries, bins covered."""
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
            # rad/s: seen too slow without a burn (only on a plant that loses energy)
            **({'uncatchable_below': self.floor} if self.floor > 0.0 else {}),
            'bins': len(self.bins),
            'complete': all(b.protocol is not None for b in self.bins),
        }

    # ------------------------------------------------------------- persistence

    def state_document(self) -> dict[str, Any]:
        """Return everything a restarted learner needs (see :mod:`.state_file`)."""
        trip = self.trip
        stored = None if trip is None else StoredTrip(
            trip.exit_sample, trip.firing, trip.recovery_from_ns
        )
        return state_document(self.params, self.config, self.trials, stored)

    def save(self, path: str | Path) -> None:
        """Write :meth:`state_document`, atomically (JSON)."""
        write_state_file(self.state_document(), path)

    @classmethod
    def resume(
        cls, path: str | Path, params: PendulumParams, config: LearnerConfig
    ) -> 'OnlineLearner':
        """Return a learner that continues from a state file (refused if corrupt or mismatched)."""
        return cls.from_document(read_state_file(path), params, config, origin=str(path))

    @classmethod
    def from_document(
        cls,
        document: Any,
        params: PendulumParams,
        config: LearnerConfig,
        origin: str = 'learner state',
        settings: EstimatorSettings | None = None,
    ) -> 'OnlineLearner':
        """Return a learner that continues from a :meth:`state_document` (``origin`` names it)."""
        trials, trip = parse_state_document(document, params, config, origin)
        learner = cls(params, config, settings=settings)
        for trial in trials:
            learner._record(trial)
        if trip is not None:  # the same trip, deadline and recovery as before the restart
            learner.trigger.firing = trip.firing
            learner._open_trip(trip.exit_sample, trip.firing)
            if trip.recovery_from_ns is not None:
                learner._start_recovery(trip.recovery_from_ns)
        learner.state_version = 0
        return learner

    # ------------------------------------------------------------- internals

    def _label(self) -> str:
        return f'learned online ({self.config.strategy}, seed {self.config.seed})'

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
            if self.floor > state.v_low and retire_below_floor(
                self.bins, state, self.floor, self.config.min_bin_width
            ):
                continue
            plan = self.strategy.propose(state, self._rng())
            if plan is None:
                split_finished_bin(
                    self.bins, state, self.strategy.verifies, self.config.min_bin_width
                )
        self.plan = plan
        # When every bin is done the trigger gets the learned (merged) table: it is
        # what the session produced, and it catches whatever the last trial left.
        table = working_table(plan, self.bins) if plan is not None else self.minimal_table()
        if table != self.table:
            self.table = table
            self.table_version += 1
            self.trigger.set_table(table)

    def _open_trip(self, m: Measurement, firing: Firing, free: bool = False) -> None:
        plan = None if free else self.plan  # free: fired with a table of a trial now stored
        low, high = burn_range(plan) if plan is not None else (0.0, 0.0)
        if plan is not None and not (
            low <= firing.boundary_speed < high and plan.direction in (0, firing.direction)
        ):
            plan = None  # left at another speed or the other way than planned: a free trip
        deadline = trip_deadline_ns(m, firing, self.params, self.config, self.window.edge)
        energy_out = float(energy_error(m.theta, m.omega, self.params))
        self.trip = Trip(firing, m, energy_out, plan, deadline)
        if self.config.distrust_model and plan is None and self.plan is not None:
            target = self.window.exit_energy(self.plan.target_speed)
            self.trip.boost = boost_schedule(m, firing, self.params, target)
        self.state_version += 1

    def _close_trip(self, m: Measurement) -> None:
        trip = self.trip
        self.trip = None
        # A recovery planned at this very tick (a wake-up answered just before the
        # sample, as the node graph does) never applied a torque: not a recovery.
        recovered = bool(self.recovery) and self.recovery[0][0] < m.t_ns
        e1 = None if recovered else float(energy_error(m.theta, m.omega, self.params))
        caught = (not recovered) and self.feedback.in_region(m.theta, m.omega)
        firing = trip.firing
        plan = trip.plan
        trial = Trial(
            index=len(self.trials),
            purpose=plan.purpose if plan is not None else 'free',
            v_low=plan.v_low if plan else 0.0,
            v_high=plan.v_high if plan else 0.0,
            boundary_speed=firing.direction * firing.boundary_speed,
            target_speed=plan.target_speed if plan else 0.0,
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
        if trial.caught and trial.purpose != 'free' and self.config.acceptance == 'settle':
            # Stored once feedback is seen to hold it. A free trip is not judged: the
            # pump goes on from the return, adding energy pass after pass.
            self.judging = Judging(trial, m.t_ns)
            self.state_version += 1
            return
        self._record(trial)

    def _judge(self, m: Measurement, left_view: bool) -> None:
        """Take one more sample of a catch being judged; store the trial once decided."""
        held = self.judging.take(m, self.config, left_view)
        if held is not None:
            trial = self.judging.trial
            self.judging = None
            trial.caught = held
            self._record(trial)

    def _record(self, trial: Trial) -> None:
        """Store a trial, tell the strategy, and plan the next one."""
        self.trials.append(trial)
        self.state_version += 1
        slack, confirmations = floor_rule(self.meter, self.config)
        if too_slow_without_burn(trial, self.window, slack):
            self.floor = seen_floor(self.trials, self.window, slack, confirmations)
        if trial.tau == 0.0 and trial.energy_back is not None and not trial.stuck:
            self.strategy.observe_free_trip(trial.boundary_speed, trial.trip_time)
        if trial.purpose != 'free':
            for state in self.bins:
                if state.v_low == trial.v_low and state.v_high == trial.v_high:
                    self.strategy.record(state, trial)
                    break
        elif self.plan is not None and (
            free_trips_in_a_row(self.trials, self.abandoned) >= MAX_FREE_TRIPS_PER_PLAN
        ):
            # The pump keeps missing this plan's exit speed: give the plan up. Derived
            # from the stored trials alone, so a resumed learner does the same.
            for state in self.bins:
                if (state.v_low, state.v_high) == (self.plan.v_low, self.plan.v_high):
                    state.done = True
            self.abandoned.append(len(self.trials))
        self._advance_plan()

    def _start_recovery(self, t_ns: int) -> None:
        """Dead-reckon from the last sighting and plan energy pumping in phase with theta'."""
        self.recovery = recovery_schedule(
            self.trip,
            t_ns,
            self.params,
            self.config.recovery_energy,
            blind_fallback=self.config.distrust_model,
        )
        self.trip.recovery_from_ns = t_ns
        self.state_version += 1
