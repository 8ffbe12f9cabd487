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
Regression check of the controllers against a recording.

The recorded ``/joint_states`` go through the project's own core
:class:`~pendulum_ros.core.feedback.FeedbackController` and
:class:`~pendulum_ros.core.controller.FeedforwardTrigger`, in stamp order, and
every recorded command is compared with what the core says for its stamp:

* feedback: the answer stamped with a sample's time must equal
  ``command(theta, omega)`` of that sample;
* feedforward: an answer stamped t (a sample's time or a timer deadline) must
  equal ``torque_at(t)`` after every sample stamped <= t, and its announced next
  switch must equal ``next_switch_ns(t)``;
* recorded firing events must match the core's firings (protocol, crossing, burn);
* feedforward answers only the samples it owes (it is near-edge only,
  :func:`~pendulum_ros.core.lockstep.near_edge_answer_owed`); each owed sample
  without an answer is a difference: the plant could have waited for it forever.

Commands of sources other than these two are counted, not checked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .run import RecordedRun
from ..core.controller import FeedforwardTrigger
from ..core.feedback import FeedbackController
from ..core.lockstep import near_edge_answer_owed
from ..core.params import PendulumParams
from ..core.protocols import ProtocolTable
from ..core.sensing import Measurement


@dataclass
class CommandCheckReport:
    """Commands checked and skipped per source, and one line per difference found."""

    checked: dict[str, int] = field(default_factory=dict)
    differences: list[str] = field(default_factory=list)
    skipped: dict[str, int] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.differences


def check_commands(
    run: RecordedRun, params: PendulumParams, table: ProtocolTable, tolerance: float = 0.0
) -> CommandCheckReport:
    """
    Check every recorded command of ``run`` against the core (see the module docstring).

    ``tolerance`` (N m) is the largest difference of effort taken as equal; a
    command stamped before the first sample (the start-up "ready" answer) is
    skipped, not checked.
    """
    report = CommandCheckReport()
    samples = list(zip(run.sample_ns.tolist(), run.theta.tolist(), run.omega.tolist()))
    by_stamp = {t: (theta, omega) for t, theta, omega in samples}
    first_sample = samples[0][0] if samples else None

    def differs(a: float, b: float) -> bool:
        return abs(a - b) > tolerance

    feedback = FeedbackController(params)
    if 'feedback' in run.commands:
        c = run.commands['feedback']
        n = 0
        for stamp, effort in zip(c.stamp_ns.tolist(), c.effort.tolist()):
            if stamp not in by_stamp:
                report.skipped['feedback'] = report.skipped.get('feedback', 0) + 1
                continue
            expected = feedback.command(*by_stamp[stamp])
            n += 1
            if differs(effort, expected):
                report.differences.append(
                    f'feedback at t = {stamp * 1e-9:.6f} s: recorded {effort:+.12g} N m, '
                    f'core says {expected:+.12g} N m'
                )
        report.checked['feedback'] = n

    trigger = FeedforwardTrigger(params, table)
    fired = []
    if 'feedforward' in run.commands or run.recorded_firings():
        c = run.commands.get('feedforward')
        answers = (
            sorted(zip(c.stamp_ns.tolist(), c.effort.tolist(), c.next_switch_ns.tolist()))
            if c
            else []
        )
        index = 0
        n = 0
        for stamp, effort, next_ns in answers:
            while index < len(samples) and samples[index][0] <= stamp:
                outcome = trigger.on_sample(Measurement(*samples[index]))
                if outcome.fired is not None:
                    fired.append(outcome.fired)
                index += 1
            if first_sample is None or stamp < first_sample:
                report.skipped['feedforward'] = report.skipped.get('feedforward', 0) + 1
                continue
            expected = trigger.torque_at(stamp)
            expected_next = trigger.next_switch_ns(stamp)
            n += 1
            if differs(effort, expected):
                report.differences.append(
                    f'feedforward at t = {stamp * 1e-9:.6f} s: recorded {effort:+.12g} N m, '
                    f'core says {expected:+.12g} N m'
                )
            elif (expected_next if expected_next is not None else -1) != next_ns:
                report.differences.append(
                    f'feedforward at t = {stamp * 1e-9:.6f} s: '
                    f'announced next switch {next_ns} ns, core says {expected_next} ns'
                )
        for t, theta, omega in samples[index:]:
            outcome = trigger.on_sample(Measurement(t, theta, omega))
            if outcome.fired is not None:
                fired.append(outcome.fired)
        report.checked['feedforward'] = n
        recorded = run.recorded_firings()
        for number, (event, firing) in enumerate(zip(recorded, fired)):
            mismatch = []
            if event.get('protocol') != firing.protocol_name:
                mismatch.append(f'protocol {event.get("protocol")} vs {firing.protocol_name}')
            for key, value in (
                ('crossing_time_ns', firing.crossing_time_ns),
                ('burn_start_ns', firing.burn_start_ns),
                ('burn_end_ns', firing.burn_end_ns),
            ):
                if key in event and int(event[key]) != value:
                    mismatch.append(f'{key} {event[key]} vs {value}')
            if mismatch:
                report.differences.append(
                    f'firing {number + 1}: recorded vs core: ' + ', '.join(mismatch)
                )
        if recorded and len(recorded) != len(fired):
            report.differences.append(
                f'{len(recorded)} firings recorded, the core fires {len(fired)} on these samples'
            )
        report.checked['firings'] = min(len(recorded), len(fired))
        if c is not None:
            missing, owed = owed_but_unanswered(samples, answers, params, table)
            report.checked['owed feedforward answers'] = owed
            report.differences += [
                f'feedforward left out the answer it owed to the sample at t = {t * 1e-9:.6f} s'
                for t in missing
            ]
    for source in run.commands:
        if source not in ('feedback', 'feedforward'):
            report.skipped[source] = len(run.commands[source].stamp_ns)
    return report


def owed_but_unanswered(
    samples, answers, params: PendulumParams, table: ProtocolTable
) -> tuple[list[int], int]:
    """
    ([sample ns the feedforward node owed an answer and gave none], number owed).

    ``samples``: (t ns, theta, omega) in stamp order; ``answers``: the node's recorded
    (stamp ns, effort, next switch ns or -1), sorted. Whether it "held" something
    before a sample is read from its last answer stamped earlier, as the plant sees it.
    """
    trigger = FeedforwardTrigger(params, table)
    answered = {stamp for stamp, _, _ in answers}
    held, index, owed, missing = False, 0, 0, []
    for t, theta, omega in samples:
        while index < len(answers) and answers[index][0] < t:
            _, effort, next_ns = answers[index]
            held = effort != 0.0 or next_ns >= 0
            index += 1
        trigger.on_sample(Measurement(t, theta, omega))
        if near_edge_answer_owed(theta, omega, t, params, trigger.holds_action_at(t), held):
            owed += 1
            if t not in answered:
                missing.append(t)
    return missing, owed
