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
The QoS of every topic of the graph, one profile per kind of traffic.

Lockstep must lose nothing: reliable everywhere, with histories deep enough that a
burst (free integration publishes ground truth on every tick) never overwrites an
unread message. Topic names are in :mod:`pendulum_ros.core.topics`.
"""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)


def keep_last(depth: int, reliable: bool = True, transient_local: bool = False) -> QoSProfile:
    """Return a keep-last profile of ``depth`` messages, reliable or not, latched or not."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if transient_local
        else DurabilityPolicy.VOLATILE,
    )


def reliable(
    depth: int, transient_local: bool = False, lease_s: float | None = None
) -> QoSProfile:
    """
    Return a reliable keep-last profile; ``lease_s`` (s) adds automatic liveliness.

    With a lease a reader learns within ``lease_s`` that the writer's process died.
    """
    profile = keep_last(depth, transient_local=transient_local)
    if lease_s is not None:
        profile.liveliness = LivelinessPolicy.AUTOMATIC
        profile.liveliness_lease_duration = Duration(nanoseconds=int(lease_s * 1e9))
    return profile


# Controllers are never behind (lockstep waits for them); recorders may be.
SENSOR_QOS = reliable(1000)
# 10 s of ticks: a recorder may lag while the plant integrates freely.
GROUND_TRUTH_QOS = reliable(10000)
# Commands carry a liveliness lease: a realtime plant zeroes the command of a source
# whose process died (it would hold its last command forever otherwise). Publisher
# and subscription must both use this profile (a writer offering no lease is
# incompatible with a reader asking for one).
COMMAND_LEASE_S = 0.5  # s
COMMAND_QOS = reliable(100, lease_s=COMMAND_LEASE_S)
# rclpy's TimeSource subscribes best-effort depth 1: the plant republishes while it waits.
CLOCK_QOS = reliable(1)
EVENTS_QOS = reliable(100, transient_local=True)  # a late monitor still sees recent firings
TABLE_QOS = reliable(1, transient_local=True)  # the latest table, also for a late node
KICK_QOS = reliable(10)
WORLD_QOS = reliable(1, transient_local=True)  # the plant's uncertainty settings, once
