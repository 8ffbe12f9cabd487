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
The plant's run on ``/pendulum/run``: when tick 0 was, and that the run has ended.

A std_msgs/String, transient local (a node that joins late still gets the latest),
YAML ``{state: running|ended, clock_mode, origin_ns, dt_ns, ticks}``: ``origin_ns`` is
the ROS time of tick 0 (0 in lockstep, system time in realtime), so a late monitor
counts time from the plant's tick 0, not from the first message it happened to get.
``ended`` is published once the plant's duration is integrated (or it was stopped):
nodes with ``end_with_plant`` then stop as on SIGTERM (:func:`follow_the_plant`), or,
the observers (monitor, markers), END_DRAIN s later (:class:`PlantEnd`,
:func:`spin_until_the_plant_ended`), so that they still take the run's last messages.
"""

from __future__ import annotations

import time
from typing import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String
import yaml

from .qos import reliable
from ..core.errors import ParameterError
from ..core.topics import RUN_TOPIC
from ..core.yaml_files import load_yaml_text

RUN_QOS = reliable(1, transient_local=True)
RUN_STATES = ('running', 'ended')
END_DRAIN = 0.5  # s (wall) an observer still takes messages after the plant's run ended
SPIN_PERIOD = 0.05  # s (wall) between looks at the end


def publish_run(node, state: str) -> None:
    """Publish the plant ``node``'s run (``state``: running or ended) on ``/pendulum/run``."""
    if getattr(node, 'run_publisher', None) is None:
        node.run_publisher = node.create_publisher(String, RUN_TOPIC, RUN_QOS)
    run = {
        'state': state,
        'clock_mode': node.mode,
        'origin_ns': int(node.origin_ns),
        'dt_ns': int(node.params.control_period_ns),
        'ticks': int(node.plant.tick),
    }
    node.run_publisher.publish(String(data=yaml.safe_dump(run, default_flow_style=True)))


def read_run(text: str) -> dict | None:
    """Return a ``/pendulum/run`` message's mapping, or None if it is not one."""
    try:
        run = load_yaml_text(text, RUN_TOPIC, ParameterError)
    except ParameterError:
        return None
    if not isinstance(run, dict) or run.get('state') not in RUN_STATES:
        return None
    if not isinstance(run.get('origin_ns'), int):
        return None
    return run


def follow_the_plant(node: Node, on_run: Callable[[dict], None]) -> None:
    """Call ``on_run(run)`` with every well-formed ``/pendulum/run`` message."""

    def on_message(message: String) -> None:
        run = read_run(message.data)
        if run is not None:
            on_run(run)

    node.create_subscription(String, RUN_TOPIC, on_message, RUN_QOS)


class PlantEnd:
    """
    When (wall clock) the plant announced its run's end, for a node that ends with it.

    Feed it every run (:meth:`note`, from the node's ``follow_the_plant`` callback);
    :meth:`over` is true END_DRAIN s after the end, if ``end_with_plant``.
    """

    def __init__(self, end_with_plant: bool):
        self.end_with_plant = end_with_plant
        self.ended_at: float | None = None  # time.monotonic() when the plant's run ended

    def note(self, run: dict) -> None:
        if run['state'] == 'ended' and self.ended_at is None:
            self.ended_at = time.monotonic()

    def over(self) -> bool:
        return (
            self.end_with_plant
            and self.ended_at is not None
            and time.monotonic() - self.ended_at > END_DRAIN
        )


def spin_until_the_plant_ended(node: Node, end: PlantEnd) -> None:
    """Spin ``node`` until rclpy shuts down or (``end_with_plant``) ``end`` is over."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not end.over():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
    finally:
        executor.remove_node(node)
