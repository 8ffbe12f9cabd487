"""The participant's side of the start-up handshake (lockstep and realtime alike).

A node on ``use_sim_time`` runs on system time until its first ``/clock``
arrives, so it must not take part before that. The announcer polls on a steady
wall-clock timer (sim time stands still during the handshake) and publishes one
"ready" command (zero effort, no wake-up) once

* its clock is live: realtime, or sim time with a ``/clock`` message seen and the
  node's clock at or past it, and
* its command publisher is matched to a subscriber (the plant is there).

The plant counts a first answer from a source as its ready signal. After that the
announcer's timer is destroyed; a plant that restarts is not supported.
"""

from __future__ import annotations

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage

from .common import make_command, time_to_ns

POLL_PERIOD = 0.02  # s, wall clock


class ReadyAnnouncer:
    def __init__(self, node: Node, command_publisher):
        self.node = node
        self.publisher = command_publisher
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

    def poll(self) -> None:
        if self.done or not self.clock_live() or self.publisher.get_subscription_count() == 0:
            return
        self.done = True
        self.publisher.publish(make_command(self.node.get_clock().now().nanoseconds, 0.0))
        self.node.destroy_timer(self.timer)
        if self.clock_subscription is not None:
            self.node.destroy_subscription(self.clock_subscription)
