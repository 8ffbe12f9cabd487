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
the estimator's model holds the feedforward burns, which the node learns from the
firing events on ``/pendulum/events`` (the firing decided on the last sample before a
gap is the one in force across it). With ``feedback_predict:=true`` (either estimator)
it acts on the sample carried from its stamp to the node's time (latency compensation:
the model with the commands it held since and the burn in force).
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory

from .estimator_parameters import declare_estimator_parameters, describe_estimator
from .events import read_firing_event
from .lifecycle import run_node
from .messages import make_command, SampleInput
from .parameters import declare_physical_parameters, refuse_undeclared_parameters
from .participant import finish_participant, ReadyAnnouncer, spin_with_sample_fast_path
from .qos import COMMAND_QOS, EVENTS_QOS
from .rclpy_adapter import take
from .timers import node_now_ns
from ..core.estimator import PassageEstimator
from ..core.feedback import FeedbackController
from ..core.sensing import Measurement
from ..core.topics import command_topic, EVENTS_TOPIC, JOINT_STATES_TOPIC

SOURCE = 'feedback'


class FeedbackNode(Node):
    """The feedback controller on the graph: one command per sample."""

    def __init__(self):
        super().__init__('feedback')
        self.params = declare_physical_parameters(self)
        self.controller = FeedbackController(self.params)
        self.settings = declare_estimator_parameters(self)
        self.estimator = None
        self.firing = None  # (decision sample ns, Firing): the last firing event heard
        if (self.settings.passage and self.settings.feedback_filter) or (
            self.settings.feedback_predict
        ):
            self.estimator = PassageEstimator(self.params, self.settings)
            self.events = self.create_subscription(
                DiagnosticArray, EVENTS_TOPIC, self.on_event, EVENTS_QOS
            )
        self.command_publisher = self.create_publisher(
            JointTrajectory, command_topic(SOURCE), COMMAND_QOS
        )
        self.samples = SampleInput(self, self.on_sample, with_delivery=True)
        self.ready = ReadyAnnouncer(self, self.command_publisher)
        refuse_undeclared_parameters(self)
        params = self.params
        self.get_logger().info(
            f'feedback K = [{params.feedback_gain_angle:g}, {params.feedback_gain_rate:g}], '
            f'|u| <= {params.max_torque:g} N m, on {JOINT_STATES_TOPIC} -> {command_topic(SOURCE)}'
            f'; {describe_estimator(self.settings)}'
        )

    def on_event(self, array: DiagnosticArray) -> None:
        """Remember the latest firing (the estimator's model holds its burn)."""
        fired = read_firing_event(array)
        if fired is not None:
            self.firing = fired

    def burn_in_force(self):
        """Return the firing in force since the estimator's last sample, or None."""
        last = self.estimator.estimate
        if self.firing is None or last is None:
            return None
        sample_ns, firing = self.firing
        kept = self.settings.certainty > 0.0 and firing.burn_end_ns > last.t_ns
        return firing if sample_ns == last.t_ns or (kept and sample_ns <= last.t_ns) else None

    def on_sample(self, sample: Measurement, delivered_ns: int | None) -> None:
        """Answer the sample with the feedback torque (zero outside the region)."""
        theta, omega = sample.theta, sample.omega
        if self.estimator is not None:
            # The firing events first: on the samples' fast path the executor serves them
            # only now and then (behind /clock), and a return into view must meet its burn
            # (in lockstep the event went out before the answer the plant waited for).
            while (event := take(self.events)) is not None:
                self.on_event(event)
            # Lockstep: the clock lags the tick; a late sample says the tick it came at.
            arrived_ns = sample.t_ns if delivered_ns is None else delivered_ns
            now_ns = max(node_now_ns(self), arrived_ns)
            self.estimator.update(sample, self.burn_in_force(), now_ns)
            theta, omega = self.estimator.feedback_state(sample)
        torque = self.controller.command(theta, omega)
        self.command_publisher.publish(make_command(sample.t_ns, torque))

    def needs_executor(self) -> bool:
        """Return True until the node reported ready (the fast path serves samples after)."""
        return not self.ready.done


def spin_feedback(node: FeedbackNode) -> None:
    """Spin the node with its samples on the fast path."""
    spin_with_sample_fast_path(node, node.samples.subscription, node.needs_executor)


def main() -> int:
    """Run the feedback node."""
    return run_node(FeedbackNode, spin_feedback, finish=finish_participant, program='feedback')


if __name__ == '__main__':
    raise SystemExit(main())
