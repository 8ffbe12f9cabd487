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
One-shot rclpy timers on the node's ROS clock that fire at a deadline, never before it.

A timer's period is deadline - clock.now(), so the deadline is exact whatever the
lag of the node's clock (in lockstep the clock may still be a tick behind the
sample that planned it); on ``use_sim_time`` it fires exactly when ``/clock``
reaches the deadline, also after a large jump of the clock.
"""

from __future__ import annotations

from typing import Callable

from rclpy.node import Node
from rclpy.timer import Timer

# rclpy truncates period * 1e9 to int ns: +0.5 ns keeps a timer from landing 1 ns early.
TIMER_SLACK_NS = 0.5


def node_now_ns(node: Node) -> int:
    """Return ``node``'s ROS time in ns (sim time on ``use_sim_time``)."""
    return node.get_clock().now().nanoseconds


class DeadlineTimers:
    """The one-shot deadline timers a node has in force."""

    def __init__(self, node: Node):
        self.node = node
        self.in_force: list[Timer] = []

    @property
    def pending(self) -> bool:
        """Return True while a timer is in force (only the executor fires it)."""
        return bool(self.in_force)

    def at(self, deadline_ns: int, action: Callable[[int], None], now_ns: int | None = None):
        """
        Call ``action(now_ns)`` once the node's clock is at or past ``deadline_ns`` (ns).

        ``now_ns``: the clock reading to plan from (default: read it now).
        """
        if now_ns is None:
            now_ns = node_now_ns(self.node)
        holder = []

        def fire() -> None:
            self.node.destroy_timer(holder[0])
            self.in_force.remove(holder[0])
            now = node_now_ns(self.node)
            if now < deadline_ns:  # never seen; kept so a clock oddity cannot act early
                self.at(deadline_ns, action, now)
                return
            action(now)

        period = max((deadline_ns - now_ns + TIMER_SLACK_NS) * 1e-9, 0.0)  # s
        holder.append(self.node.create_timer(period, fire))
        self.in_force.append(holder[0])

    def cancel_all(self) -> None:
        """Destroy every timer in force."""
        for timer in self.in_force:
            self.node.destroy_timer(timer)
        self.in_force = []
