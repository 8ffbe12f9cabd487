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
A tap on the running graph: every topic's raw CDR bytes, as the recorder subscribes them.

For ``pendulum-ros live-view``: discovers the graph's topics (every
``DISCOVERY_PERIOD`` s), subscribes each one with the QoS its publishers offer
(:func:`recorded_topics.recording_qos`, like the recorder) and ``raw=True``, and
hands ``(topic, type name, ros2msg definition)`` once per topic to ``on_topic``
and ``(topic, CDR bytes)`` per message to ``on_message``. The topics the recorder
never records (``/rosout``, ``/parameter_events``, ...) are left out too.
"""

from __future__ import annotations

import re
from typing import Callable

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from .recorded_topics import message_class, recording_qos
from .recorder import DEFAULT_EXCLUDE
from ..recording.schema import message_definition, SchemaError

DISCOVERY_PERIOD = 0.1  # s (wall): a lockstep run is over in seconds
HISTORY_DEPTH = 100  # messages per topic DDS may hold for a slow viewer


class GraphTap(Node):
    """Subscribes every topic of the graph raw and passes the bytes on."""

    def __init__(
        self,
        on_topic: Callable[[str, str, str], None],
        on_message: Callable[[str, bytes], None],
    ):
        super().__init__('live_view')
        self.on_topic, self.on_message = on_topic, on_message
        self.exclude = [re.compile(pattern) for pattern in DEFAULT_EXCLUDE]
        self.subscribed: dict[str, object] = {}
        self.scan()
        self.create_timer(DISCOVERY_PERIOD, self.scan)

    def scan(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.subscribed or any(p.search(name) for p in self.exclude):
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if len(types) != 1 or not publishers:
                continue  # two types on one name cannot be shown; no publisher yet: later
            type_name = types[0]
            try:
                message_type = message_class(type_name)
                definition = message_definition(type_name).text
            except (SchemaError, ValueError, AttributeError, ModuleNotFoundError) as error:
                self.get_logger().warning(f'not serving {name} [{type_name}]: {error}')
                self.subscribed[name] = None
                continue
            self.on_topic(name, type_name, definition)
            self.subscribed[name] = self.create_subscription(
                message_type,
                name,
                lambda data, topic=name: self.on_message(topic, data),
                recording_qos(publishers, set(), HISTORY_DEPTH),
                raw=True,
            )


def spin_tap(tap: GraphTap, stop: Callable[[], bool], period: float = 0.05) -> None:
    """Spin ``tap`` until ``stop()`` is true or rclpy shuts down (Ctrl-C)."""
    executor = SingleThreadedExecutor(context=tap.context)
    executor.add_node(tap)
    try:
        while not stop():
            executor.spin_once(timeout_sec=period)
    except ExternalShutdownException:
        pass
    finally:
        executor.remove_node(tap)
