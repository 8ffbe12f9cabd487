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
What both plant loops share: the start-up handshake, taking commands, serving the rest.

The start (:func:`handshake`) waits until every source has seen ``/clock`` (in
lockstep) and answered, and the recorders are matched. Then each loop takes the
commands straight from their subscriptions (:func:`take_commands`, on the wait set
of :mod:`.rclpy_adapter`) and lets the executor serve kicks, parameter services and
events every ``SPIN_EVERY_TICKS`` ticks.
"""

from __future__ import annotations

import math
import os
import time
from typing import TYPE_CHECKING

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .lifecycle import stop_requested
from .rclpy_adapter import take
from ..core.errors import PendulumError
from ..core.topics import GROUND_TRUTH_TOPIC

if TYPE_CHECKING:
    from .plant import PlantNode

REPUBLISH_PERIOD = 0.1  # s wall: /clock is re-sent while waiting (rclpy subscribes best-effort)
SPIN_EVERY_TICKS = 20  # ticks: kicks and parameter services are served this often
HANDSHAKE_POLL = 0.02  # s wall between looks at the graph during the start-up handshake
HANDSHAKE_LOG_PERIOD = 5.0  # s wall between "waiting for" lines


class GraphError(PendulumError):
    """The graph the plant found is not one it can run in (e.g. a second plant)."""


def handshake(node: PlantNode, executor: SingleThreadedExecutor) -> None:
    """
    Wait (wall clock) until every source answered and the recorders are matched.

    In lockstep the plant re-sends ``/clock`` at 0 meanwhile: a source may only answer
    once it runs on sim time (nobody may run on system time).
    """
    wanted_truth = node.get_parameter('wait_for_recorders').value
    last_send = last_log = -math.inf
    start = time.monotonic()
    while True:
        now = time.monotonic()
        if node.clock_publisher is not None and now - last_send >= REPUBLISH_PERIOD:
            node.publish_clock(0)
            last_send = now
        missing = node.book.not_ready()
        sensors = node.sample_publisher.get_subscription_count()
        truth = node.truth_publisher.get_subscription_count()
        if (
            not missing
            and sensors >= len(node.book.sources) + wanted_truth
            and truth >= wanted_truth
        ):
            break
        if now - last_log >= HANDSHAKE_LOG_PERIOD:
            node.get_logger().info(
                f'waiting for {", ".join(missing) or "matching"} ({sensors} sensor, '
                f'{truth}/{wanted_truth} ground-truth subscribers, {now - start:.0f} s)'
            )
            last_log = now
        if stop_requested():
            raise ExternalShutdownException()
        refuse_a_second_graph(node)
        executor.spin_once(timeout_sec=HANDSHAKE_POLL)
    refuse_a_second_graph(node)
    node.get_logger().info(f'all sources ready after {time.monotonic() - start:.2f} s: starting')


def refuse_a_second_graph(node: PlantNode) -> None:
    """
    Refuse to run (GraphError) beside another plant or a second source of a command topic.

    Two graphs in one ROS domain hear each other: each plant would sum the other's
    commands and each monitor and recorder would mix both pendulums. The plant looks
    before it starts: one writer of ground truth (itself), one per command topic.
    """
    domain = os.environ.get('ROS_DOMAIN_ID', '0')
    writers = node.get_publishers_info_by_topic(GROUND_TRUTH_TOPIC)
    if len(writers) > 1:
        raise GraphError(
            f'another plant publishes {GROUND_TRUTH_TOPIC} in ROS_DOMAIN_ID={domain} '
            f'({len(writers)} writers, nodes {names(writers)}): two graphs in one domain would '
            'steer each other; run this one with another ROS_DOMAIN_ID'
        )
    for source, subscription in node.command_subscriptions.items():
        writers = node.get_publishers_info_by_topic(subscription.topic_name)
        if len(writers) > 1:
            raise GraphError(
                f"command source '{source}' has {len(writers)} writers on "
                f'{subscription.topic_name} in ROS_DOMAIN_ID={domain} (nodes {names(writers)}): '
                'a second graph or a second node of that name; run one per domain'
            )


def names(endpoints) -> str:
    """Return the nodes of rclpy TopicEndpointInfos, comma-separated."""
    return ', '.join(
        sorted(
            f'{e.node_namespace.rstrip("/")}/{e.node_name}'
            if '_UNKNOWN_' not in e.node_name
            else '(not named yet)'
            for e in endpoints
        )
    )


def take_commands(node: PlantNode) -> None:
    """Hand every command waiting on the command topics, in order, to ``node.on_command``."""
    for source, subscription in node.command_subscriptions.items():
        message = take(subscription)
        while message is not None:
            node.on_command(source, message)
            message = take(subscription)
