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
What the recorder and the replayer need to know of a topic besides its bytes.

Its message class (from its type name), whether its messages start with a
``std_msgs/Header``, and its QoS: the recorder's follows the publishers it found
(or the flags of a topic entry given ahead of them), the replayer's follows what
the recorded publishers offered (rosbag2's ``offered_qos_profiles``).
"""

from __future__ import annotations

import importlib

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
import yaml

from .qos import keep_last
from ..recording.bag import OfferedQos
from ..recording.schema import split_type_name


def message_class(type_name: str) -> type:
    """Return the generated Python class of ``pkg/msg/Type`` (as rosidl_runtime_py would)."""
    package, name = split_type_name(type_name)
    return getattr(importlib.import_module(f'{package}.msg'), name)


def first_field_is_header(definition: str) -> bool:
    """Return True if a ``.msg`` definition's first field is a ``std_msgs/Header``."""
    for line in definition.splitlines():
        line = line.split('#', 1)[0].strip()
        if line:
            return line.split()[0] in ('std_msgs/Header', 'std_msgs/msg/Header')
    return False


def parse_topic_entry(entry: str) -> tuple[str, str | None, set[str]]:
    """Return (name, type or None, flags) of ``/name[:pkg/msg/Type[:flag,flag]]``."""
    name, _, rest = entry.partition(':')
    type_name, _, flags = rest.partition(':')
    return name, type_name or None, set(filter(None, flags.split(',')))


def offered_profiles(publishers) -> list[OfferedQos]:
    """Return the QoS each publisher (rclpy TopicEndpointInfo) offers, as recorded."""

    def policy(value) -> str:
        return value.name.lower()

    return [
        OfferedQos(
            policy(p.qos_profile.history),
            int(p.qos_profile.depth),
            policy(p.qos_profile.reliability),
            policy(p.qos_profile.durability),
        )
        for p in publishers
    ]


def recording_qos(publishers, flags: set[str], depth: int) -> QoSProfile:
    """
    Return the QoS to record a topic with: reliable and latched when all its publishers are.

    With no publisher yet (a typed topic entry), reliable and volatile unless ``flags``
    say ``best_effort`` or ``transient_local``.
    """
    if publishers:
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
        latched = all(
            p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers
        )
    else:
        reliable = 'best_effort' not in flags
        latched = 'transient_local' in flags
    return keep_last(depth, reliable=reliable, transient_local=latched)


def replay_qos(metadata: dict, depth: int) -> QoSProfile:
    """Return the QoS to replay a channel with: what its recorded publishers offered."""
    reliable, latched = True, False
    try:
        profiles = yaml.safe_load(metadata.get('offered_qos_profiles', '')) or []
        if profiles:
            reliable = all(str(p.get('reliability')) in ('reliable', '1') for p in profiles)
            latched = all(str(p.get('durability')) in ('transient_local', '1') for p in profiles)
    except yaml.YAMLError:
        pass
    return keep_last(depth, reliable=reliable, transient_local=latched)
