"""The participant's side of the start-up handshake (lockstep and realtime alike).

A node on ``use_sim_time`` runs on system time until its first ``/clock``
arrives, so it must not take part before that. The announcer polls on a steady
wall-clock timer (sim time stands still during the handshake) and publishes one
"ready" command (zero effort, no wake-up) once

* its clock is live: realtime, or sim time with a ``/clock`` message seen and the
  node's clock at or past it, and
* its command publisher is matched to the plant and to ``wait_for_recorders``
  more subscribers, and every other publisher it was given (its event topics)
  to ``wait_for_recorders`` subscribers: a recorder started beside the graph
  then records the node's first answers too (the plant, which starts the run,
  only waits for recorders on its own sensor and ground-truth topics).

The plant counts a first answer from a source as its ready signal. After that the
announcer's timer is destroyed; a plant that restarts is not supported.
"""

from __future__ import annotations

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage

from .common import int_descriptor, make_command, time_to_ns

POLL_PERIOD = 0.02  # s, wall clock
RECORDER_WAIT_PARAMETER = "wait_for_recorders"


def declare_recorder_wait(node: Node) -> int:
    """Declare (once) and read the participant's ``wait_for_recorders`` parameter."""
    if not node.has_parameter(RECORDER_WAIT_PARAMETER):
        node.declare_parameter(
            RECORDER_WAIT_PARAMETER, 0,
            int_descriptor("report ready only once this many recorders (beyond the plant) subscribe the node's command and event topics", 0, 100),
        )
    return int(node.get_parameter(RECORDER_WAIT_PARAMETER).value)


class ReadyAnnouncer:
    def __init__(self, node: Node, command_publisher, recorded_publishers=()):
        self.node = node
        self.publisher = command_publisher
        self.recorded_publishers = tuple(recorded_publishers)
        self.recorders = declare_recorder_wait(node)
        self.sim_time = bool(node.get_parameter("use_sim_time").value)
        self.first_clock_ns: int | None = None
        self.done = False
        self.clock_subscription = (
            node.create_subscription(ClockMessage, "/clock", self.on_clock, 1) if self.sim_time else None
        )
        self.timer = node.create_timer(POLL_PERIOD, self.poll, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def on_clock(self, message: ClockMessage) -> None:
        if self.first_clock_ns is None:
            self.first_clock_ns = time_to_ns(message.clock)

    def clock_live(self) -> bool:
        if not self.sim_time:
            return True
        return self.first_clock_ns is not None and self.node.get_clock().now().nanoseconds >= self.first_clock_ns

    def matched(self) -> bool:
        """The plant and the recorders are matched to the node's publishers."""
        if self.publisher.get_subscription_count() < 1 + self.recorders:
            return False
        return all(p.get_subscription_count() >= self.recorders for p in self.recorded_publishers)

    def poll(self) -> None:
        if self.done or not self.clock_live() or not self.matched():
            return
        self.done = True
        self.publisher.publish(make_command(self.node.get_clock().now().nanoseconds, 0.0))
        self.node.destroy_timer(self.timer)
        if self.clock_subscription is not None:
            self.node.destroy_subscription(self.clock_subscription)
