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
The hybrid feedback/feedforward controller of the paper's Algorithm 1.

Two decision pieces, each a pure state machine (time and measurement in,
torque out), so that the ROS nodes and the in-process reference simulator run
the very same code:

* :class:`~pendulum_ros.core.feedback.FeedbackController` -- saturated -Kx in
  the feedback region, zero elsewhere (the feedback node).
* :class:`FeedforwardTrigger` -- on the last visible sample before the
  decision boundary, look up the protocol for |theta'_0| and schedule the burn
  -u_max sign(theta'_0) on [t_c + t1, t_c + t1 + tau) (the feedforward node,
  which realises the schedule with timers).

:class:`HybridController` composes them the way the plant does: it holds each
controller's latest command and applies their saturated sum (:func:`applied_torque`).

Times are integer nanoseconds (ROS time's own representation), so that a
burn's switching instants compare exactly between the graph and the reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
import math
from typing import Iterable

from .dynamics import saturate
from .estimator import CERTAINTY_STEPS, EstimatorSettings, LOOKAHEAD_STEPS, PassageEstimator
from .feedback import FeedbackController, FeedbackRegion
from .params import PendulumParams
from .protocols import ProtocolTable
from .sensing import Measurement, predicted_exit_time_ns

BOUNDARY_INSET = 1e-9  # rad, see boundary_state


class Mode(IntEnum):
    """What the hybrid controller is doing at a control step."""

    FEEDBACK = 0  # visible and in the feedback region: u = sat(-Kx)
    COAST_IN_VIEW = 1  # visible, outside the feedback region: u = 0
    FEEDFORWARD_WAIT = 2  # out of view, protocol chosen, before t1
    FEEDFORWARD_BURN = 3  # out of view, burning: u = -u_max sign(theta'_0)
    COAST_OUT_OF_VIEW = 4  # out of view, no burn pending (after it, or none)


@dataclass(frozen=True)
class Firing:
    """
    A protocol chosen at a decision-boundary crossing.

    ``protocol_index`` is None when the crossing speed lies outside the table
    (nothing is burnt). Times in ns, speeds in rad/s, t1/tau in s, torque N m.
    """

    protocol_index: int | None
    protocol_name: str
    boundary_speed: float  # |theta'_0|, rad/s
    direction: int  # sign of theta'_0: +1 or -1
    crossing_time_ns: int
    t1: float  # s
    tau: float  # s
    burn_start_ns: int
    burn_end_ns: int
    torque: float  # N m during the burn
    # How late the burn starts (decided after burn_start_ns: latency > t1). A report of
    # when the news came, not part of the decision: firings compare without it.
    late_ns: int = field(default=0, compare=False)
    sigma_speed: float = 0.0  # rad/s, the estimator's sigma of boundary_speed (0: last sample)
    sigma_time: float = 0.0  # s, the estimator's sigma of the crossing time

    @property
    def burns(self) -> bool:
        return self.burn_end_ns > self.burn_start_ns

    def switches_after(self, t_ns: int) -> list[int]:
        """
        Return the burn's switch times (its start, its end) later than ``t_ns``, in order.

        Parameters
        ----------
        t_ns : int
            A time (ns), e.g. the sample the firing was decided on.

        Returns
        -------
        list of int
            The times (ns) at which the torque changes after ``t_ns``; empty for a
            firing that does not burn.

        """
        if not self.burns:
            return []
        return [t for t in (self.burn_start_ns, self.burn_end_ns) if t > t_ns]


@dataclass(frozen=True)
class SampleOutcome:
    """What a sample did to the trigger: a new firing and/or a cancelled one."""

    fired: Firing | None = None
    cancelled: Firing | None = None


class FeedforwardTrigger:
    """
    Chooses and times feedforward burns from the visible samples alone.

    Rules:

    * A sample predicted to be the last before the window edge (see
      :func:`~pendulum_ros.core.sensing.predicted_exit_time_ns`) fires the
      protocol for its speed, relative to the estimated crossing time.
    * Any other visible sample cancels a firing still in force: in view the
      pendulum is under feedback or coasts (Algorithm 1), never burnt.
    * A new table is consulted from the next crossing on; a firing already
      chosen keeps its t1 and tau, so a table never changes mid-burn.

    With ``settings.estimator == 'passage'`` the same rules run on the passage
    estimate (:class:`~pendulum_ros.core.estimator.PassageEstimator`, kept in
    :attr:`estimator`) instead of the raw sample, with one more: a sample whose
    predicted next angle is within ``margin`` sigma of the edge fires too, timed
    to the edge the estimate coasts to (so the true last sample is never taken
    for an inner one). With ``certainty`` > 0 it fires instead on the first
    sample of a passage, moving outward, whose boundary-speed sigma is at most
    ``certainty`` rad/s, and keeps that firing for the rest of the passage.
    Burns are timed from the sample's stamp; a firing decided after its burn
    was due carries how late (``Firing.late_ns``). With ``feedback_predict`` the
    :attr:`estimator` is kept under either rule: it carries each sample to
    ``now_ns`` for the feedback (``estimator.feedback_state``).
    """

    def __init__(
        self,
        params: PendulumParams,
        table: ProtocolTable,
        settings: EstimatorSettings | None = None,
        region: FeedbackRegion | None = None,
    ):
        self.params = params
        self.table = table
        self.firing: Firing | None = None
        self.settings = settings or EstimatorSettings()
        self.estimator = (
            PassageEstimator(params, self.settings, region)
            if self.settings.passage or self.settings.feedback_predict
            else None
        )
        self.locked = False  # a firing on certainty holds for the rest of its passage

    def set_table(self, table: ProtocolTable) -> None:
        """Use ``table`` from the next crossing on (the current firing is kept)."""
        self.table = table

    def on_sample(self, measurement: Measurement, now_ns: int | None = None) -> SampleOutcome:
        """
        Take one sample (stamped with the instant it describes) at time ``now_ns``.

        ``now_ns`` (default: the stamp) is when the sample is acted on; a burn
        due before it starts late, by ``Firing.late_ns``.
        """
        now_ns = measurement.t_ns if now_ns is None else now_ns
        previous = self.firing
        estimator = self.estimator
        if estimator is not None:
            estimator.update(measurement, previous, now_ns)
        if estimator is None or estimator.exact:
            crossing_ns = predicted_exit_time_ns(measurement, self.params)
            if crossing_ns is None:
                self.firing = None
                return SampleOutcome(cancelled=previous)
            self.firing = self._fire(crossing_ns, measurement.omega, now_ns)
            return SampleOutcome(fired=self.firing, cancelled=previous)
        if self.settings.certainty > 0.0:
            if estimator.started or estimator.feedback.in_region(
                estimator.estimate.theta, estimator.estimate.omega
            ):
                self.locked = False
            if self.locked:
                return SampleOutcome()
        crossing = estimator.crossing(CERTAINTY_STEPS) if self.settings.certainty > 0.0 and (
            estimator.certain()
        ) else None
        self.locked = crossing is not None
        if crossing is None and estimator.near_edge():
            crossing = estimator.crossing(LOOKAHEAD_STEPS)
        if crossing is None:
            self.firing = None
            return SampleOutcome(cancelled=previous)
        self.firing = self._fire(
            crossing.crossing_time_ns,
            crossing.boundary_speed,
            now_ns,
            crossing.sigma_speed,
            crossing.sigma_time,
        )
        return SampleOutcome(fired=self.firing, cancelled=previous)

    def _fire(
        self,
        crossing_ns: int,
        omega: float,
        now_ns: int,
        sigma_speed: float = 0.0,
        sigma_time: float = 0.0,
    ) -> Firing:
        index = self.table.lookup(omega)
        direction = 1 if omega > 0.0 else -1
        if index is None:
            name, t1, tau = 'uncovered', 0.0, 0.0
        else:
            row = self.table[index]
            name, t1, tau = row.name, row.t1, row.tau
        burn_start = crossing_ns + int(round(t1 * 1e9))
        burn_end = burn_start + int(round(tau * 1e9))
        late = now_ns - burn_start if burn_end > burn_start and now_ns > burn_start else 0
        return Firing(
            protocol_index=index,
            protocol_name=name,
            boundary_speed=abs(float(omega)),
            direction=direction,
            crossing_time_ns=crossing_ns,
            t1=t1,
            tau=tau,
            burn_start_ns=burn_start,
            burn_end_ns=burn_end,
            torque=-direction * self.params.max_torque,
            late_ns=late,
            sigma_speed=sigma_speed,
            sigma_time=sigma_time,
        )

    def burning(self, t_ns: int) -> bool:
        firing = self.firing
        return firing is not None and firing.burn_start_ns <= t_ns < firing.burn_end_ns

    def torque_at(self, t_ns: int) -> float:
        """Feedforward torque (N m) in force at time ``t_ns``."""
        return self.firing.torque if self.burning(t_ns) else 0.0

    def next_switch_ns(self, t_ns: int) -> int | None:
        """
        Earliest time after ``t_ns`` at which the torque changes without a sample.

        The conservative lookahead a lockstep plant needs: until then this
        controller cannot act unless a sample arrives.
        """
        firing = self.firing
        if firing is None or not firing.burns:
            return None
        for switch in (firing.burn_start_ns, firing.burn_end_ns):
            if switch > t_ns:
                return switch
        return None

    def holds_action_at(self, t_ns: int) -> bool:
        """
        Tell whether an answer at ``t_ns`` carries something: a torque or a next switch.

        What a lockstep plant must wait on (``core.lockstep.near_edge_answer_owed``):
        a non-zero torque, or a switch still to come.
        """
        return self.torque_at(t_ns) != 0.0 or self.next_switch_ns(t_ns) is not None

    def pending(self, t_ns: int) -> bool:
        """Tell whether a chosen burn has not started yet at ``t_ns``."""
        firing = self.firing
        return firing is not None and firing.burns and t_ns < firing.burn_start_ns


def controller_mode(
    measurement: Measurement | None,
    in_feedback_region: bool,
    trigger: FeedforwardTrigger,
    t_ns: int,
) -> Mode:
    """Return the :class:`Mode` of a step, from what the controllers know at ``t_ns``."""
    if measurement is not None:
        return Mode.FEEDBACK if in_feedback_region else Mode.COAST_IN_VIEW
    if trigger.burning(t_ns):
        return Mode.FEEDFORWARD_BURN
    if trigger.pending(t_ns):
        return Mode.FEEDFORWARD_WAIT
    return Mode.COAST_OUT_OF_VIEW


def applied_torque(commands: Iterable[float], params: PendulumParams) -> float:
    """
    Return the torque the plant applies for its held commands (N m): their saturated sum.

    The commands are summed left to right from 0.0, in the order given -- feedback,
    feedforward, learner in the reference simulator and the learning session, the
    ``command_sources`` order in the plant node's command book -- and the sum is then
    clipped to [-u_max, u_max]. The one fixed order makes the floating-point sum, and
    so a lockstep run of the graph, bit-for-bit the reference's.
    """
    total = 0.0
    for command in commands:
        total = total + command
    return float(saturate(total, params))


@dataclass(frozen=True)
class ControlOutput:
    torque: float  # N m, saturated sum applied over the next control period
    mode: Mode
    sample: SampleOutcome | None  # what this step's sample did, if there was one


class HybridController:
    """
    Algorithm 1: feedback and feedforward trigger, summed like the plant sums.

    Call :meth:`update` once per control step with the step's time and the
    sensor's measurement (None when out of view). The feedback command is
    held between samples, exactly as the plant holds the last command it got.
    """

    def __init__(
        self,
        params: PendulumParams,
        table: ProtocolTable,
        region: FeedbackRegion | None = None,
        settings: EstimatorSettings | None = None,
    ):
        self.params = params
        self.feedback = FeedbackController(params, region)
        self.trigger = FeedforwardTrigger(params, table, settings, self.feedback.region)
        self.feedback_command = 0.0  # N m, last command of the feedback controller

    def update(self, t_ns: int, measurement: Measurement | None) -> ControlOutput:
        """Take the step at ``t_ns`` with the sample delivered then (None: none)."""
        sample = None
        in_region = False
        if measurement is not None:
            sample = self.trigger.on_sample(measurement, t_ns)
            theta, omega = measurement.theta, measurement.omega
            if self.trigger.estimator is not None:
                theta, omega = self.trigger.estimator.feedback_state(measurement)
            in_region = self.feedback.in_region(theta, omega)
            self.feedback_command = self.feedback.command(theta, omega)
        torque = applied_torque((self.feedback_command, self.trigger.torque_at(t_ns)), self.params)
        return ControlOutput(
            torque, controller_mode(measurement, in_region, self.trigger, t_ns), sample
        )


def boundary_state(boundary_speed: float, params: PendulumParams) -> tuple[float, float]:
    """
    (theta, theta') on the decision boundary leaving the window at ``boundary_speed``.

    Positive speeds leave through theta = pi + w, negative through pi - w. The
    angle sits 1 nrad inside the edge so that the sample at t = 0 is visible
    whatever the rounding of pi + w; the crossing follows within nanoseconds.
    """
    if boundary_speed == 0.0 or not math.isfinite(boundary_speed):
        raise ValueError(
            f'boundary speed must be a finite non-zero rad/s value, got {boundary_speed!r}'
        )
    inside_edge = params.visible_half_width - BOUNDARY_INSET
    return (math.pi + math.copysign(inside_edge, boundary_speed), float(boundary_speed))
