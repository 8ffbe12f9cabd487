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
Go on once the graph shows what a node needs at start-up, or after a bound (wall time).

The feedback node's filter follows the feedforward node's answers (both given the same
estimator settings, :func:`~pendulum_ros.core.feedforward_view.feedback_follows`), and an
answer sent before the two are matched is lost (the command topics are volatile). So the
feedforward node reports ready only once the feedback node's reader is on its command
topic (its ready announcer then waits until that reader is matched too), and the
feedback node once the feedforward's writer is matched. Past the bound each goes on and
says so: a graph without the other node still runs.
"""

from __future__ import annotations

import time
from typing import Callable

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

POLL_PERIOD = 0.02  # s (wall) between looks
WAIT_S = 5.0  # s (wall): the bound


def when_seen(node: Node, seen: Callable[[], bool], then: Callable[[bool], None]) -> None:
    """Call ``then(True)`` once ``seen()`` holds, or ``then(False)`` after ``WAIT_S`` s."""
    deadline = time.monotonic() + WAIT_S
    timer = None

    def poll() -> None:
        met = seen()
        if met or time.monotonic() >= deadline:
            node.destroy_timer(timer)
            then(met)

    timer = node.create_timer(POLL_PERIOD, poll, clock=Clock(clock_type=ClockType.STEADY_TIME))


def has_reader(node: Node, topic: str, name: str) -> bool:
    """Tell whether node ``name`` has a reader on ``topic`` (as ``node`` sees the graph)."""
    return any(reader.node_name == name for reader in node.get_subscriptions_info_by_topic(topic))
