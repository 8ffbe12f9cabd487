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
The feedforward burn as a node that does not decide it learns it: from the trigger's answers.

The feedback's passage filter models the torque the plant holds between two samples:
its own command plus the feedforward burn in force since the previous sample
(:meth:`~pendulum_ros.core.estimator.PassageEstimator.update`'s ``burn``). In process
that burn is the trigger's firing after the previous sample. On the graph the
feedback node learns it from the feedforward node's answers (one topic, delivered in
order), by these rules:

* Every answer of the trigger carries its whole plan from the answer's stamp on
  (:func:`plan_of`): the torque then and each switch still to come with its torque (a
  firing has at most two, the burn's start and end). Only a sample changes the
  firing, so the plan of the answer to a sample holds until the next sample.
* An answer to a sample is marked as one and stamped with the sample's stamp, which
  tells it apart from the answers to the trigger's wake-ups (its burn timers, which
  carry the same firing) and from the answer to the next sample (which the trigger
  may have sent already when the feedback takes that sample).
* **Lockstep rule:** before it acts on a sample, the feedback must hold the trigger's
  answer to the previous sample whenever the plant waited for that answer
  (:meth:`FeedforwardView.owed`: on every sample, or for a near-edge-only trigger on
  the samples :meth:`~pendulum_ros.core.lockstep.CommandBook.awaited_on_sample`
  awaits it on). The plant published this sample only after that answer came, so it
  exists and the node waits for it (:meth:`FeedforwardView.knows`). An answer not
  owed says "0 N m, no switch" (the trigger fires only where the plant waits for it),
  so the plan in force is the last one, which holds nothing by then.

The firing events on ``/pendulum/feedforward/events`` cannot serve: DDS does not order them with
the samples, and no event does not say "no firing". A trigger that stays silent past
the node's wall-clock bound is :attr:`FeedforwardView.silent` (not waited for) until
it answers again, as the plant declares a source stale.
"""

from __future__ import annotations

from dataclasses import dataclass

from .lockstep import near_edge_sample
from .params import PendulumParams
from .sensing import Measurement

NEVER_NS = 2**62  # ns: the end of a burn whose end no answer has said yet (after any sample)


@dataclass(frozen=True)
class Burn:
    """A feedforward burn as the estimator takes it: torque N m on [start, end) ns."""

    burn_start_ns: int
    burn_end_ns: int
    torque: float


@dataclass(frozen=True)
class FeedforwardPlan:
    """The trigger's torque from ``stamp_ns`` on: ``torque`` N m, then each (switch ns, N m)."""

    stamp_ns: int
    torque: float
    switches: tuple[tuple[int, float], ...] = ()

    def torque_at(self, t_ns: int) -> float:
        """Return the torque (N m) the plan holds at ``t_ns`` (a switch applies from its time)."""
        torque = self.torque
        for switch_ns, value in self.switches:
            if switch_ns <= t_ns:
                torque = value
        return torque

    def holds_at(self, t_ns: int) -> bool:
        """Tell whether an answer at ``t_ns`` would carry a torque or a switch to come."""
        return self.torque_at(t_ns) != 0.0 or any(s > t_ns for s, _ in self.switches)

    def burn(self) -> Burn | None:
        """Return the burn the plan holds from its stamp on (None: none)."""
        start, torque = (self.stamp_ns, self.torque) if self.torque != 0.0 else (None, 0.0)
        for switch_ns, value in self.switches:
            if start is None and value != 0.0:
                start, torque = switch_ns, value
            elif start is not None and value != torque:
                return Burn(start, switch_ns, torque)
        return None if start is None else Burn(start, NEVER_NS, torque)


def plan_of(trigger, t_ns: int) -> FeedforwardPlan:
    """
    Return the plan of a :class:`~pendulum_ros.core.controller.FeedforwardTrigger` at ``t_ns``.

    The torque in force at ``t_ns`` and every switch of its firing after it.
    """
    firing = trigger.firing
    switches = firing.switches_after(t_ns) if firing is not None else []
    return FeedforwardPlan(
        t_ns, trigger.torque_at(t_ns), tuple((s, trigger.torque_at(s)) for s in switches)
    )


def feedback_follows(settings) -> bool:
    """Tell whether a feedback node on these estimator settings follows the trigger's answers."""
    return settings is not None and (
        (settings.passage and settings.feedback_filter) or settings.feedback_predict
    )


def declares_near_edge_only(settings) -> bool:
    """
    Tell whether a trigger on these estimator settings answers only near the edge.

    Its declared waiting rule (:mod:`~pendulum_ros.core.lockstep`): so under the
    paper's rule and any estimator believing a noiseless sensor (the estimate is the
    sample); the passage estimator on noise may fire away from the raw sample's edge
    and answers every sample. ``settings``: an
    :class:`~pendulum_ros.core.estimator.EstimatorSettings`, None for the default.
    """
    if settings is None or not settings.passage:
        return True
    return settings.noise_angle == settings.noise_rate == 0.0


class FeedforwardView:
    """What a follower (the feedback node) holds of the trigger's answers (module docstring)."""

    def __init__(self, params: PendulumParams, near_edge_only: bool = False):
        """
        Start with nothing heard; ``near_edge_only``: the rule expected before any answer.

        The follower knows it from the settings both share (:func:`declares_near_edge_only`),
        so a trigger's first answer it missed (sent before the two were matched) leaves it
        no sample it would wait for in vain; every answer then says the rule itself.
        """
        self.params = params
        self.near_edge_only = near_edge_only  # the trigger's waiting rule (its latest answer)
        self.answers: dict[int, FeedforwardPlan] = {}  # sample stamp ns -> its answer's plan
        self.silent = False  # the trigger did not answer within the follower's bound

    def receive(self, plan: FeedforwardPlan, answers_sample: bool, near_edge_only: bool):
        """Take one answer of the trigger, in arrival order."""
        self.near_edge_only = near_edge_only
        self.silent = False
        if answers_sample:
            self.answers[plan.stamp_ns] = plan

    def plan_before(self, t_ns: int) -> FeedforwardPlan | None:
        """Return the plan of the latest answer to a sample stamped before ``t_ns``, if any."""
        earlier = [stamp for stamp in self.answers if stamp < t_ns]
        return self.answers[max(earlier)] if earlier else None

    def owed(self, sample: Measurement, delivered_ns: int) -> bool:
        """
        Tell whether the plant waited for the trigger's answer to ``sample``.

        ``delivered_ns``: the tick the plant published it at. The plant's rule
        (:meth:`~pendulum_ros.core.lockstep.CommandBook.awaited_on_sample`) on what the
        trigger last said: always, unless it is near-edge only, held nothing then, the
        sample is no sync sample and the pendulum cannot leave the window within a step.
        """
        if not self.near_edge_only:
            return True
        held = self.plan_before(sample.t_ns)
        return (held is not None and held.holds_at(delivered_ns)) or near_edge_sample(
            sample.theta, sample.omega, sample.t_ns, self.params
        )

    def knows(self, sample: Measurement, delivered_ns: int) -> bool:
        """Tell whether the follower may act on the sample after ``sample`` (lockstep rule)."""
        return self.silent or sample.t_ns in self.answers or not self.owed(sample, delivered_ns)

    def burn_since(self, sample: Measurement | None) -> Burn | None:
        """
        Return the burn in force since ``sample`` (the previous one; None: no sample yet).

        The plan of the answer to it, else the latest before it (which holds nothing by
        then when the answer was not owed). Answers older than that are forgotten.
        """
        if sample is None:
            return None
        plan = self.answers.get(sample.t_ns) or self.plan_before(sample.t_ns)
        if plan is not None:
            self.answers = {s: p for s, p in self.answers.items() if s >= plan.stamp_ns}
        return None if plan is None else plan.burn()
