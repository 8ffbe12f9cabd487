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
Feedback node: saturated -Kx on every sample inside the feedback region, zero outside.

Subscribes ``/joint_states``; answers every sample on ``/pendulum/command/feedback``
(stamped with the sample's time, no wake-up: it only ever acts on a sample). With
``estimator:=passage`` and ``feedback_filter:=true`` it acts on the passage estimate
(:class:`~pendulum_ros.core.estimator.PassageEstimator`) instead of the raw sample;
the estimator's model holds the feedforward burn in force since the previous sample,
which the node learns from the feedforward node's answers on
``/pendulum/command/feedforward`` (:mod:`pendulum_ros.core.feedforward_view`). In
lockstep (``use_sim_time``) it acts on a sample only once it holds the answer to the
previous sample that the plant waited for (the view's rule), so it models the burn the
reference models; an owed answer not here ``feedforward_timeout`` s (wall) after that
previous sample came (a dead feedforward node: give the plant's ``stale_timeout``, so
that the two give up together) marks the trigger silent until it answers again. With
``feedback_predict:=true`` (either estimator) it acts on the sample carried from its
stamp to the node's time (latency compensation: the model with the commands it held
since and the burn in force). It reports ready once the feedforward's writer is
matched (:mod:`.startup_wait`).
"""

from __future__ import annotations

import time

from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory

from .estimator_parameters import declare_estimator_parameters, describe_estimator
from .lifecycle import run_node
from .messages import make_command, read_answers_sample, read_await_policy, read_plan, SampleInput
from .parameters import (
    declare_physical_parameters,
    float_descriptor,
    refuse_undeclared_parameters,
)
from .participant import (
    declare_recorder_wait,
    finish_participant,
    ReadyAnnouncer,
    spin_with_sample_fast_path,
)
from .qos import COMMAND_QOS
from .rclpy_adapter import SubscriptionWaitSet, take
from .startup_wait import WAIT_S, when_seen
from .timers import node_now_ns
from ..core.estimator import PassageEstimator
from ..core.feedback import FeedbackController
from ..core.feedforward_view import declares_near_edge_only, feedback_follows, FeedforwardView
from ..core.sensing import Measurement
from ..core.topics import command_topic, JOINT_STATES_TOPIC

SOURCE = 'feedback'
FEEDFORWARD = 'feedforward'
# s (wall): the default of feedforward_timeout, the plant's default stale_timeout.
FEEDFORWARD_WAIT_S = 2.0


class FeedbackNode(Node):
    """The feedback controller on the graph: one command per sample."""

    def __init__(self):
        super().__init__('feedback')
        self.params = declare_physical_parameters(self)
        self.controller = FeedbackController(self.params)
        self.settings = declare_estimator_parameters(self)
        self.estimator = None
        # The feedforward node's waiting rule, from the estimator settings both are given.
        self.view = FeedforwardView(self.params, declares_near_edge_only(self.settings))
        # (Measurement, tick ns it came at, monotonic s it came at): the last sample acted on
        self.previous = None
        self.declare_parameter(
            'feedforward_timeout',
            FEEDFORWARD_WAIT_S,
            float_descriptor(
                "lockstep, filter or feedback_predict on: wall time the feedforward's answer to "
                'a sample may take, from that sample on, before the filter goes on without it '
                "(give the plant's stale_timeout)",
                's',
                0.05,
                3600.0,
                read_only=True,
            ),
        )
        self.answer_timeout = self.get_parameter('feedforward_timeout').value
        self.lockstep = bool(self.get_parameter('use_sim_time').value)
        self.command_publisher = self.create_publisher(
            JointTrajectory, command_topic(SOURCE), COMMAND_QOS
        )
        self.samples = SampleInput(self, self.on_sample, with_delivery=True)
        self.ready = None
        declare_recorder_wait(self)  # read by the ready announcer, which may start later
        if feedback_follows(self.settings):
            self.estimator = PassageEstimator(self.params, self.settings)
            self.answers = self.create_subscription(
                JointTrajectory, command_topic(FEEDFORWARD), self.on_answer, COMMAND_QOS
            )
            self.answer_wait = SubscriptionWaitSet(self.context, [self.answers])
        if self.estimator is not None and self.lockstep:
            # Ready only once the trigger's answers can reach us: the first one owed counts.
            when_seen(self, lambda: self.answers.get_publisher_count() >= 1, self.on_matched)
        else:
            self.ready = ReadyAnnouncer(self, self.command_publisher)
        refuse_undeclared_parameters(self)
        params = self.params
        self.get_logger().info(
            f'feedback K = [{params.feedback_gain_angle:g}, {params.feedback_gain_rate:g}], '
            f'|u| <= {params.max_torque:g} N m, on {JOINT_STATES_TOPIC} -> {command_topic(SOURCE)}'
            f'; {describe_estimator(self.settings)}'
        )

    def on_matched(self, matched: bool) -> None:
        """Start the ready announcer: the feedforward's writer is matched, or never was."""
        if not matched:  # not waited for until it speaks (core.feedforward_view)
            self.view.silent = True
            self.get_logger().warning(
                f'no writer of {command_topic(FEEDFORWARD)} within {WAIT_S:g} s: '
                'the filter models no burn until the feedforward node answers'
            )
        self.ready = ReadyAnnouncer(self, self.command_publisher)

    def on_answer(self, message: JointTrajectory) -> None:
        """Take one answer of the feedforward node (its plan; the view keeps it)."""
        plan = read_plan(message)
        if plan is None:
            self.get_logger().warning(
                f'dropped a malformed answer from {FEEDFORWARD}: points without one finite '
                'effort each, or a bad stamp (its burn is not modelled)'
            )
            return
        self.view.receive(plan, read_answers_sample(message), read_await_policy(message))

    def take_answers(self) -> None:
        """Take every feedforward answer queued (the fast path does not serve them)."""
        while (message := take(self.answers)) is not None:
            self.on_answer(message)

    def burn_in_force(self):
        """
        Return the feedforward burn in force since the previous sample (None: none).

        Lockstep: first wait for the answer to it the plant waited for (the view's rule).
        """
        self.take_answers()
        if self.previous is None:
            return None
        previous, delivered_ns, came_at = self.previous
        if self.lockstep:
            # From when the previous sample came: the plant began waiting for the answer
            # about then, so a dead feedforward is given up by both at about one time.
            deadline = came_at + self.answer_timeout
            while not self.view.knows(previous, delivered_ns):
                left = deadline - time.monotonic()
                if left > 0.0:
                    self.answer_wait.wait(int(left * 1e9) + 1)
                    self.take_answers()
                    continue
                self.take_answers()  # a last look: a starved process may have it queued
                if not self.view.knows(previous, delivered_ns):
                    self.view.silent = True
                    self.get_logger().error(
                        f'no feedforward answer to the sample at {previous.t_ns} ns within '
                        f'{self.answer_timeout:g} s (wall): going on without it'
                    )
                break
        return self.view.burn_since(previous)

    def on_sample(self, sample: Measurement, delivered_ns: int | None) -> None:
        """Answer the sample with the feedback torque (zero outside the region)."""
        theta, omega = sample.theta, sample.omega
        if self.estimator is not None:
            came_at = time.monotonic()
            # Lockstep: the clock lags the tick; a late sample says the tick it came at.
            arrived_ns = sample.t_ns if delivered_ns is None else delivered_ns
            now_ns = max(node_now_ns(self), arrived_ns)
            self.estimator.update(sample, self.burn_in_force(), now_ns)
            self.previous = (sample, arrived_ns, came_at)
            theta, omega = self.estimator.feedback_state(sample)
        torque = self.controller.command(theta, omega)
        self.command_publisher.publish(make_command(sample.t_ns, torque))

    def needs_executor(self) -> bool:
        """Return True until the node reported ready (the fast path serves samples after)."""
        return self.ready is None or not self.ready.done


def spin_feedback(node: FeedbackNode) -> None:
    """Spin the node with its samples on the fast path."""
    spin_with_sample_fast_path(node, node.samples.subscription, node.needs_executor)


def main() -> int:
    """Run the feedback node."""
    return run_node(FeedbackNode, spin_feedback, finish=finish_participant, program='feedback')


if __name__ == '__main__':
    raise SystemExit(main())
