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
Markers node: the pendulum as a ``visualization_msgs/MarkerArray`` for RViz and Foxglove.

Not part of the control loop: it reads the plant's ground truth and the
feedforward command, and publishes on ``/pendulum/markers`` (frame ``world``)
every ``1 / rate`` s of the plant's stamps (50 Hz of sim time by default, in
lockstep and realtime alike), stamped like the ground truth it shows. The
picture is :func:`pendulum_ros.core.scene.scene`: rod and bob at the true angle,
the visible window as an arc, the sensor-denied region shaded, the bob red while
the burn is on, a caption with the time and the phase.
"""

from __future__ import annotations

from collections import deque

from geometry_msgs.msg import Point
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from .lifecycle import run_node
from .messages import read_command, time_to_ns
from .parameters import (
    declare_physical_parameters,
    float_descriptor,
    int_descriptor,
    read_only_descriptor,
    refuse_undeclared_parameters,
    string_descriptor,
)
from .plant_run import follow_the_plant, PlantEnd, spin_until_the_plant_ended
from .qos import COMMAND_QOS, GROUND_TRUTH_QOS, keep_last, SENSOR_QOS
from ..core.scene import PhaseTracker, scene, Shape
from ..core.topics import command_topic, GROUND_TRUTH_TOPIC, JOINT_STATES_TOPIC, MARKERS_TOPIC

MARKERS_QOS = keep_last(10)  # reliable, volatile: a viewer that joins late sees the next one
NS_PER_S = 1_000_000_000
MATCH_POLL = 0.05  # s (wall) between looks for the recorders of the markers
MARKER_TYPES = {
    'line': Marker.LINE_STRIP,
    'triangles': Marker.TRIANGLE_LIST,
    'sphere': Marker.SPHERE,
    'text': Marker.TEXT_VIEW_FACING,
}


def to_marker(shape: Shape, marker_id: int, header, namespace: str) -> Marker:
    """Return ``shape`` (x-z plane, m) as a Marker in ``header``'s frame."""
    marker = Marker(header=header, ns=namespace, id=marker_id, action=Marker.ADD)
    marker.type = MARKER_TYPES[shape.kind]
    marker.color = ColorRGBA(
        r=shape.color[0], g=shape.color[1], b=shape.color[2], a=shape.color[3]
    )
    marker.pose.orientation.w = 1.0
    points = [Point(x=x, y=0.0, z=z) for x, z in shape.points]
    if shape.kind in ('sphere', 'text'):
        marker.pose.position = points[0]
        marker.scale.x = marker.scale.y = marker.scale.z = shape.size
        marker.text = shape.text
    else:
        marker.points = points
        marker.scale.x = shape.size if shape.kind == 'line' else 1.0
        marker.scale.y = marker.scale.z = 1.0
    return marker


class MarkersNode(Node):
    """Turns the ground truth and the burn into markers at a viewer rate."""

    def __init__(self):
        super().__init__('markers')
        self.params = declare_physical_parameters(self)
        self.declare_parameter(
            'rate',
            50.0,
            float_descriptor(
                "marker arrays per s of the plant's time", 'Hz', 1.0, 1000.0, read_only=True
            ),
        )
        self.declare_parameter(
            'frame_id', 'world', string_descriptor('frame of the markers', read_only=True)
        )
        self.declare_parameter(
            'end_with_plant',
            False,
            read_only_descriptor("stop once the plant announces its run's end"),
        )
        self.declare_parameter(
            'wait_for_recorders',
            0,
            int_descriptor(
                'subscribe the plant only once this many recorders subscribe the markers '
                '(a plant waiting for this node then starts only when they see every array)',
                0,
                100,
            ),
        )
        refuse_undeclared_parameters(self)
        self.recorders = int(self.get_parameter('wait_for_recorders').value)
        self.plant_end = PlantEnd(bool(self.get_parameter('end_with_plant').value))
        self.period_ns = int(round(NS_PER_S / self.get_parameter('rate').value))
        self.frame_id = self.get_parameter('frame_id').value or 'world'
        self.tracker = PhaseTracker(self.params)
        self.pending = deque()  # (stamp ns, effort N m) of feedforward commands not yet in force
        self.burn_effort = 0.0  # N m, the feedforward command in force
        self.next_ns = None  # the stamp from which the next array is due
        self.origin_ns = None  # the plant's tick 0 (from /pendulum/run), else the first tick seen
        follow_the_plant(self, self.on_run)
        self.published = 0
        self.publisher = self.create_publisher(MarkerArray, MARKERS_TOPIC, MARKERS_QOS)
        self.samples = 0
        self.subscribed = False
        # A wall-clock timer: sim time stands still until the plant starts.
        self.match_timer = self.create_timer(
            MATCH_POLL, self.subscribe_when_matched, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self.subscribe_when_matched()

    def subscribe_when_matched(self) -> None:
        """Subscribe the plant's topics once the markers' recorders are matched."""
        if self.subscribed or self.publisher.get_subscription_count() < self.recorders:
            return
        self.subscribed = True
        self.match_timer.cancel()
        self.create_subscription(JointState, GROUND_TRUTH_TOPIC, self.on_truth, GROUND_TRUTH_QOS)
        self.create_subscription(
            JointTrajectory, command_topic('feedforward'), self.on_command, COMMAND_QOS
        )
        # Subscribed like the monitor does, so that a plant told wait_for_recorders counts
        # this node on both of its topics and starts only once it sees the whole run.
        self.create_subscription(JointState, JOINT_STATES_TOPIC, self.on_sample, SENSOR_QOS)

    def on_sample(self, _message: JointState) -> None:
        self.samples += 1

    def on_run(self, run: dict) -> None:
        self.origin_ns = run['origin_ns']  # times from the plant's tick 0, also when late
        self.plant_end.note(run)

    def on_command(self, message: JointTrajectory) -> None:
        try:
            stamp_ns, effort, _ = read_command(message)
        except ValueError:
            return  # the plant refuses it too; nothing to show
        self.pending.append((stamp_ns, effort))

    def on_truth(self, message: JointState) -> None:
        t_ns = time_to_ns(message.header.stamp)
        while self.pending and self.pending[0][0] <= t_ns:
            self.burn_effort = self.pending.popleft()[1]
        theta, omega = float(message.position[0]), float(message.velocity[0])
        burning = self.burn_effort != 0.0
        phase = self.tracker.update(theta, omega, burning)  # every tick: no excursion missed
        if self.origin_ns is None:
            self.origin_ns = t_ns
        if self.next_ns is not None and t_ns < self.next_ns:
            return
        # every period of the plant's time since its tick 0
        self.next_ns = t_ns + self.period_ns - (t_ns - self.origin_ns) % self.period_ns
        header = message.header
        header.frame_id = self.frame_id
        t = (t_ns - self.origin_ns) / NS_PER_S
        shapes = scene(t, theta, burning, phase, self.params)
        self.publisher.publish(
            MarkerArray(markers=[to_marker(s, k, header, s.name) for k, s in enumerate(shapes)])
        )
        self.published += 1


def spin_markers(node: MarkersNode) -> None:
    """Spin until stopped, or with ``end_with_plant`` until shortly after the run's end."""
    spin_until_the_plant_ended(node, node.plant_end)


def main() -> int:
    """Run the markers node."""
    return run_node(MarkersNode, spin_markers, program='markers')


if __name__ == '__main__':
    raise SystemExit(main())
