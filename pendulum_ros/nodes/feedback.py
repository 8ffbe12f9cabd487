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
(stamped with the sample's time, no wake-up: it only ever acts on a sample).
"""

from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import JointState

from .common import (
    COMMAND_QOS,
    command_topic,
    declare_physical_parameters,
    JOINT_STATES_TOPIC,
    make_command,
    read_sample,
    run_node,
    SENSOR_QOS,
)
from .participant import finish_participant, ReadyAnnouncer, spin_with_sample_fast_path
from ..core.feedback import FeedbackController

SOURCE = 'feedback'


class FeedbackNode(Node):
    def __init__(self):
        super().__init__('feedback')
        self.params = declare_physical_parameters(self)
        self.controller = FeedbackController(self.params)
        self.dropped = 0  # non-finite or malformed samples, never acted on
        self.command_publisher = self.create_publisher(
            type(make_command(0, 0.0)), command_topic(SOURCE), COMMAND_QOS
        )
        self.samples = self.create_subscription(
            JointState, JOINT_STATES_TOPIC, self.on_sample, SENSOR_QOS
        )
        self.ready = ReadyAnnouncer(self, self.command_publisher)
        self.get_logger().info(
            f'feedback K = [{self.params.feedback_gain_angle:g}, {self.params.feedback_gain_rate:g}], '
            f'|u| <= {self.params.max_torque:g} N m, on {JOINT_STATES_TOPIC} -> {command_topic(SOURCE)}'
        )

    def on_sample(self, message: JointState) -> None:
        m = read_sample(message)
        if m is None:
            self.dropped += 1
            return
        torque = self.controller.command(m.theta, m.omega)
        self.command_publisher.publish(make_command(m.t_ns, torque))


def spin_feedback(node: FeedbackNode) -> None:
    spin_with_sample_fast_path(node, node.samples, lambda: not node.ready.done)


def main() -> int:
    return run_node(FeedbackNode, spin_feedback, finish=finish_participant)


if __name__ == '__main__':
    raise SystemExit(main())
