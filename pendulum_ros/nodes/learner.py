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
Learner node: online exploration that fills the protocol table (core ``OnlineLearner``).

A lockstep participant like feedback: it answers every sample and each of its own
wake-ups (overdue deadline, recovery switch points) on ``/pendulum/command/learner``
with its command and its next wake-up. The plant must list it in ``command_sources``
(``[feedback, feedforward, learner]``, that order: the reference sums them so).

The table it plans with reaches the feedforward node through that node's parameter
service (:mod:`.learner_tables`); the sample that produced it is answered only after
the reply, so the trigger decides the next crossing with the reference's table.

It learns only from ``/joint_states`` (never the ground truth), each sample as of
the time it arrived (lockstep: the tick the plant says it delivered it at, realtime:
the node's clock; ``messages.read_delivered_ns``), as the in-process session passes
the tick: under sensor latency it acts on a sample as old as it is. It saves its state
file whenever that changes (a trip left or ended, a trial, a recovery planned), before
it answers the tick, so a restarted learner goes on with the same trip; it publishes
one DiagnosticArray per trial on ``/pendulum/learner/events``. When every bin is done
and the pendulum is caught it hands over the learned table, writes the session files
into ``output_dir``, prints ``LEARNER_SUMMARY {json}`` and (``exit_when_done``) exits.
"""

from __future__ import annotations

from functools import partial
import json

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from .events import status_array, trial_event
from .learner_parameters import declare_learner_parameters
from .learner_tables import TableHandshake, write_session_files
from .lifecycle import run_node
from .messages import make_command, SampleInput
from .parameters import declare_physical_parameters, refuse_undeclared_parameters
from .participant import (
    declare_recorder_wait,
    finish_participant,
    ReadyAnnouncer,
    spin_with_sample_fast_path,
)
from .qos import COMMAND_QOS, EVENTS_QOS, TABLE_QOS
from .timers import DeadlineTimers, node_now_ns
from ..core.learning.session import learner_takes_sample, next_action_ns
from ..core.learning.session_end import Ending, MAX_TRIPS_AFTER_DONE, SessionEnd
from ..core.protocols import table_to_yaml
from ..core.sensing import Measurement
from ..core.topics import command_topic, LEARNER_EVENTS_TOPIC, TABLE_TOPIC

SOURCE = 'learner'


class LearnerNode(Node):
    """The online learner on the graph."""

    def __init__(self):
        super().__init__('learner')
        self.params = declare_physical_parameters(self)
        settings = declare_learner_parameters(self)
        declare_recorder_wait(self)  # read by the ready announcer, once the table is in place
        refuse_undeclared_parameters(self)
        self.config = settings.config
        self.state_file = settings.state_file
        self.output_dir = settings.output_dir
        self.learner = settings.start_learner(self.params)
        self.trials_saved = len(self.learner.trials)
        self.saved_version = self.learner.state_version
        self.done = False
        self.exit_requested = False
        self.session_end = SessionEnd()
        self.acted_ns = 0  # when the learner last acted: a sample's arrival, a wake-up
        self.wakeup = DeadlineTimers(self)
        self.command_publisher = self.create_publisher(
            JointTrajectory, command_topic(SOURCE), COMMAND_QOS
        )
        self.event_publisher = self.create_publisher(
            DiagnosticArray, LEARNER_EVENTS_TOPIC, EVENTS_QOS
        )
        self.table_publisher = self.create_publisher(String, TABLE_TOPIC, TABLE_QOS)
        self.tables = TableHandshake(self, settings.feedforward_node)
        self.samples = SampleInput(self, self.on_sample, with_delivery=True)
        # Ready only once the feedforward node uses our table: the first sample must meet it.
        self.ready = None
        self.tables.push_once_served(
            self.learner.table, self.learner.table_version, self.become_ready
        )
        self.get_logger().info(settings.describe(self.learner))

    def become_ready(self) -> None:
        """Start the ready announcer (the first table is in place)."""
        self.ready = ReadyAnnouncer(
            self, self.command_publisher, [self.event_publisher], self.answer_ready
        )

    def answer_ready(self, now_ns: int) -> None:
        """
        Give the first answer; a learner resumed mid-trip announces its wake-up in it.

        Resumed in the middle of a trip out of view, it has a wake-up to announce (the
        overdue deadline, or its recovery's next switch), or is already overdue; in
        lockstep the plant is still waiting for the killed learner's answer at exactly
        that tick, so the trip goes on as if nothing had happened.
        """
        self.acted_ns = now_ns
        self.learner.on_time(now_ns)
        self.store_state()
        self.answer(now_ns)

    def on_sample(self, sample: Measurement, delivered_ns: int | None) -> None:
        """Learn from the sample as of its arrival; answer it (after a table push it asked for)."""
        t_ns = sample.t_ns
        if self.done:
            self.answer(t_ns)
            return
        learner = self.learner
        # Lockstep: the clock is never past the tick, the delivery tick is said if later.
        arrived_ns = max(node_now_ns(self), t_ns if delivered_ns is None else delivered_ns)
        self.acted_ns = arrived_ns
        # Its command holds from the stamp, or from the arrival if a switch came due by then.
        held_ns = learner_takes_sample(learner, sample, arrived_ns)
        self.store_state()
        ending = self.session_end.judge(learner, sample)
        if ending is not None:
            if ending is Ending.GIVEN_UP:
                self.get_logger().warning(
                    'every bin is done, but the learned table has not caught the pendulum in '
                    f'{MAX_TRIPS_AFTER_DONE} trips; ending anyway'
                )
            self.end_session(held_ns)
        elif learner.table_version != self.tables.pushed_version:
            self.tables.push(learner.table, learner.table_version, partial(self.answer, held_ns))
        else:
            self.answer(held_ns)

    def on_wakeup(self, now_ns: int) -> None:
        """Act at a wake-up (overdue deadline, recovery switch); answer the tick."""
        self.acted_ns = now_ns
        self.learner.on_time(now_ns)
        self.store_state()  # a recovery planned now is kept before it is announced
        self.answer(now_ns)

    def answer(self, t_ns: int) -> None:
        """Publish the command in force at ``t_ns`` and the next wake-up (the lookahead)."""
        dt_ns = self.params.control_period_ns
        next_ns = None if self.done else next_action_ns(self.learner, t_ns, self.acted_ns, dt_ns)
        command = 0.0 if self.done else self.learner.command
        next_effort = self.learner.command_at(next_ns) if next_ns is not None else 0.0
        self.command_publisher.publish(make_command(t_ns, command, next_ns, next_effort))
        self.wakeup.cancel_all()
        if next_ns is not None:
            self.wakeup.at(next_ns, self.on_wakeup)

    def needs_executor(self) -> bool:
        """Return True while the executor must spin: start-up, a wake-up, a table push."""
        starting = self.ready is None or not self.ready.done
        return starting or self.wakeup.pending or self.tables.in_flight > 0

    def store_state(self) -> None:
        """
        Save the state file if the learner's state changed, and announce new trials.

        Changed: a trip left or ended, a trial, a recovery planned. Called before the
        answer: a kill after it loses nothing the answer depended on.
        """
        if self.learner.state_version == self.saved_version:
            return
        self.saved_version = self.learner.state_version
        if self.state_file is not None:
            self.learner.save(self.state_file)
        new_trials = self.learner.trials[self.trials_saved:]
        summary = self.learner.summary() if new_trials else {}
        for trial in new_trials:
            event = trial_event(trial, summary['bins_covered'], summary['bins'])
            self.event_publisher.publish(event)
            self.get_logger().info(event.status[0].message)
        self.trials_saved += len(new_trials)

    def end_session(self, t_ns: int) -> None:
        """Write and publish the learned table; answer, and exit, once the trigger has it."""
        self.done = True
        table = self.learner.learned_table()
        summary = self.learner.summary()
        if self.output_dir is not None:
            write_session_files(self.output_dir, table, self.learner.minimal_table(), summary)
        text = table_to_yaml(table)
        self.table_publisher.publish(String(data=text))  # latched: late joiners get it
        values = {'event': 'finished', 'summary': json.dumps(summary), 'table_yaml': text}
        self.event_publisher.publish(
            status_array(t_ns, SOURCE, DiagnosticStatus.OK, 'learning finished', values)
        )
        self.get_logger().info(
            f'learned {self.config.v_min:.2f}-{self.config.v_max:.2f} rad/s in '
            f'{summary["trials"]} trials ({summary["failed"]} failed, '
            f'{summary["recovered"]} recovered); handing the table to the feedforward node'
        )

        def after() -> None:
            self.answer(t_ns)
            print(f'LEARNER_SUMMARY {json.dumps(summary)}', flush=True)
            self.exit_requested = bool(self.get_parameter('exit_when_done').value)

        self.tables.push(table, -1, after)

    def should_stop(self) -> bool:
        """Return True once the session ended and the node is to exit."""
        return self.exit_requested


def spin_learner(node: LearnerNode) -> None:
    """Spin the node with its samples on the fast path until it is done."""
    spin_with_sample_fast_path(
        node, node.samples.subscription, node.needs_executor, stop=node.should_stop
    )


def main() -> int:
    """Run the learner node."""
    return run_node(LearnerNode, spin_learner, finish=finish_participant, program='learner')


if __name__ == '__main__':
    raise SystemExit(main())
