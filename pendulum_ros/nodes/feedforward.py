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
Feedforward node: the decision-boundary trigger, its burn realised with rclpy timers.

On every sample it asks the core :class:`FeedforwardTrigger` (fire / cancel). At a
firing it publishes an event and creates two timers on ROS time, one for the
burn's start and one for its end, each with period = deadline - clock.now(), so
the deadline is exact whatever the lag of the node's clock (in lockstep the clock
may still be a tick behind the sample). A timer callback answers with the
trigger's torque at its time and its switches to come (every answer carries the whole
plan; an answer to a sample is tagged as one: the feedback node's filter learns the burn
from them, ``core.feedforward_view``). The table comes from ``table_file`` (parameter,
re-settable) and ``/pendulum/protocol_table`` (String, YAML); a bad one is refused, the old kept.
With ``estimator:=passage`` (``nodes/estimator_parameters.py``) the trigger decides on
the passage estimate and the node answers every sample; a firing decided after its
burn was due is logged with how late, and its event carries ``burn_late_ns``. When the
feedback node follows its answers it reports ready only with that reader matched too
(:mod:`.startup_wait`).
"""

from __future__ import annotations

from functools import partial

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from .estimator_parameters import declare_estimator_parameters, describe_estimator
from .events import firing_event, status_array
from .lifecycle import run_node
from .messages import make_command, SampleInput
from .parameters import (
    add_validator,
    declare_physical_parameters,
    refuse_undeclared_parameters,
    string_descriptor,
)
from .participant import declare_recorder_wait, finish_participant, ReadyAnnouncer
from .participant import spin_with_sample_fast_path
from .qos import COMMAND_QOS, EVENTS_QOS, TABLE_QOS
from .startup_wait import has_reader, WAIT_S, when_seen
from .timers import DeadlineTimers, node_now_ns
from ..core.controller import FeedforwardTrigger
from ..core.errors import TableError
from ..core.feedforward_view import declares_near_edge_only, feedback_follows, plan_of
from ..core.lockstep import near_edge_answer_owed
from ..core.protocols import load_table, ProtocolTable, table_from_dict
from ..core.sensing import Measurement
from ..core.topics import command_topic, EVENTS_TOPIC, TABLE_TOPIC
from ..core.yaml_files import load_yaml_text
from ..paths import default_table_file

SOURCE = 'feedforward'
FOLLOWER = 'feedback'  # the node whose filter follows the answers (feedback_follows)


class FeedforwardNode(Node):
    """The decision-boundary trigger on the graph, its burns on deadline timers."""

    def __init__(self):
        super().__init__('feedforward')
        self.params = declare_physical_parameters(self)
        self.declare_parameter(  # the default is the shipped table's path: what is in use
            'table_file',
            str(default_table_file()),
            string_descriptor('protocol table YAML; empty: the shipped config/protocols.yaml'),
        )
        table_file = self.get_parameter('table_file').value or str(default_table_file())
        self.settings = declare_estimator_parameters(self)
        self.trigger = FeedforwardTrigger(self.params, load_table(table_file), self.settings)
        # The passage estimator may fire away from the raw sample's edge: answer every sample.
        self.near_edge_only = declares_near_edge_only(self.settings)
        self.burn_timers = DeadlineTimers(self)
        # The last answer carried a non-zero torque or a switch (the ready one: no).
        self.last_answer_held = False
        self.command_publisher = self.create_publisher(
            JointTrajectory, command_topic(SOURCE), COMMAND_QOS
        )
        self.event_publisher = self.create_publisher(DiagnosticArray, EVENTS_TOPIC, EVENTS_QOS)
        add_validator(self, {'table_file': self.on_table_file})
        self.samples = SampleInput(self, self.on_sample, with_delivery=True)
        self.create_subscription(String, TABLE_TOPIC, self.on_table_message, TABLE_QOS)
        self.ready = None
        declare_recorder_wait(self)  # read by the ready announcer, which may start later
        if feedback_follows(self.settings):  # its answers must reach the feedback node too
            seen = partial(has_reader, self, command_topic(SOURCE), FOLLOWER)
            when_seen(self, seen, self.announce)
        else:
            self.announce(True)
        refuse_undeclared_parameters(self)
        self.get_logger().info(
            f'protocol table {table_file}: {self.describe_table(self.trigger.table)}; '
            f'{describe_estimator(self.settings)}'
        )

    def announce(self, seen: bool) -> None:
        """Start the ready announcer (it waits for every reader seen to be matched)."""
        if not seen:
            message = f'no {FOLLOWER} node on {command_topic(SOURCE)} within {WAIT_S:g} s'
            self.get_logger().warning(message + ': reporting ready without it')
        # Its first answer already declares the near-edge rule: a plant that took a plain
        # "ready" from it would wait for it on every sample, which it no longer answers.
        self.ready = ReadyAnnouncer(
            self, self.command_publisher, [self.event_publisher], self.answer
        )

    # --- tables ---------------------------------------------------------------------

    @staticmethod
    def describe_table(table: ProtocolTable) -> str:
        """Return one line on what ``table`` covers."""
        low, high = table.coverage
        source = table.source or 'no source'
        return f'{len(table)} protocols covering {low:g}-{high:g} rad/s ({source})'

    def table_event(self, level: bytes, message: str, values: dict[str, str]) -> None:
        """Publish a table event (accepted or refused) on the events topic."""
        self.event_publisher.publish(
            status_array(node_now_ns(self), SOURCE, level, message, values)
        )

    def use_table(self, table: ProtocolTable, origin: str) -> None:
        """Use ``table`` from the next crossing on; say so."""
        self.trigger.set_table(table)
        message = (
            f'table accepted from {origin}: {self.describe_table(table)} '
            '(used from the next crossing)'
        )
        self.get_logger().info(message)
        self.table_event(DiagnosticStatus.OK, message, {'event': 'table_accepted'})

    def refuse_table(self, reason: str, origin: str) -> None:
        """Keep the table in force; say why the new one was refused."""
        message = f'table refused from {origin}, keeping the old one: {reason}'
        self.get_logger().error(message)
        self.table_event(
            DiagnosticStatus.ERROR, message, {'event': 'table_refused', 'reason': reason}
        )

    def on_table_file(self, value) -> str | None:
        """Validate and use a new ``table_file``; return the reason it is refused, or None."""
        path = value or str(default_table_file())
        try:
            table = load_table(path)
        except TableError as error:
            self.refuse_table(str(error), f'parameter table_file = {path!r}')
            return str(error)
        self.use_table(table, f'file {path}')
        return None

    def on_table_message(self, message: String) -> None:
        """Use a table published as YAML, or refuse it."""
        try:
            document = load_yaml_text(message.data, TABLE_TOPIC, TableError)
            table = table_from_dict(document, source_name=TABLE_TOPIC)
        except TableError as error:
            self.refuse_table(str(error), TABLE_TOPIC)
            return
        self.use_table(table, TABLE_TOPIC)

    # --- samples and timers --------------------------------------------------------------

    def on_sample(self, sample: Measurement, delivered_ns: int | None) -> None:
        """Ask the trigger; at a firing publish its event and arm the burn's deadlines."""
        sample_ns = sample.t_ns
        now = node_now_ns(self)
        # Acted on at its arrival (lockstep: the clock lags; a late sample says its tick).
        arrived_ns = max(now, sample_ns if delivered_ns is None else delivered_ns)
        outcome = self.trigger.on_sample(sample, arrived_ns)
        if outcome.cancelled is not None:
            self.burn_timers.cancel_all()
        fired = outcome.fired
        if fired is not None:
            self.event_publisher.publish(firing_event(fired, 'fired', sample_ns))
            if fired.late_ns > 0:
                missed = ' (the whole burn is missed)' if fired.late_ns >= fired.burn_end_ns - (
                    fired.burn_start_ns
                ) else ''
                self.get_logger().warning(
                    f'{fired.protocol_name}: burn starts {fired.late_ns * 1e-6:.3f} ms late'
                    f'{missed}: the sample stamped {sample_ns} ns came after the burn start '
                    f'(t1 = {fired.t1:.3f} s)'
                )
            for deadline in fired.switches_after(sample_ns):
                self.burn_timers.at(deadline, self.answer, now)
        # Answers that say "0 N m, no wake-up" on samples the plant does not wait on are
        # left out (core.lockstep.near_edge_answer_owed): one message per sample less.
        holds = self.trigger.holds_action_at(sample_ns)
        if not self.near_edge_only or near_edge_answer_owed(
            sample.theta, sample.omega, sample_ns, self.params, holds, self.last_answer_held
        ):
            self.answer(sample_ns, answers_sample=True)

    def answer(self, t_ns: int, answers_sample: bool = False) -> None:
        """Publish the torque in force at ``t_ns`` and the switches to come (the whole plan)."""
        plan = plan_of(self.trigger, t_ns)
        switches = plan.switches
        self.last_answer_held = plan.holds_at(t_ns)
        # Near-edge only: the trigger fires only on a sample whose next step leaves the
        # window, and otherwise answers 0 N m / no wake-up unless a firing is held.
        self.command_publisher.publish(
            make_command(
                t_ns,
                plan.torque,
                *(switches[0] if switches else (None, 0.0)),
                near_edge_only=self.near_edge_only,
                then=switches[1] if len(switches) > 1 else None,
                answers_sample=answers_sample,
            )
        )

    def needs_executor(self) -> bool:
        """
        Return True while the executor must spin: before ready, and while timers are in force.

        The burn's timers fire on /clock, which only the executor serves (out of view,
        where no samples come anyway).
        """
        return self.ready is None or not self.ready.done or self.burn_timers.pending


def spin_feedforward(node: FeedforwardNode) -> None:
    """Spin the node with its samples on the fast path."""
    spin_with_sample_fast_path(node, node.samples.subscription, node.needs_executor)


def main() -> int:
    """Run the feedforward node."""
    return run_node(
        FeedforwardNode, spin_feedforward, finish=finish_participant, program='feedforward'
    )


if __name__ == '__main__':
    raise SystemExit(main())
