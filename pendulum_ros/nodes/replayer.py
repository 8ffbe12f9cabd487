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

"""The ROS side of ``pendulum-ros replay``: publishers for recorded topics, raw CDR out on schedule."""

from __future__ import annotations

import importlib
import signal
import time

import numpy as np
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
import yaml

from ..paths import use_fastdds_profile
from ..recording.schema import split_type_name

REPLAY_DEPTH = 1000  # publisher history: a listener that lags a little still gets everything


def qos_from_channel(metadata: dict) -> QoSProfile:
    """Reliability and durability the recorded publishers offered (rosbag2's channel metadata)."""
    reliable, latched = True, False
    try:
        profiles = yaml.safe_load(metadata.get('offered_qos_profiles', '')) or []
        if profiles:
            reliable = all(str(p.get('reliability')) in ('reliable', '1') for p in profiles)
            latched = all(str(p.get('durability')) in ('transient_local', '1') for p in profiles)
    except yaml.YAMLError:
        pass
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=REPLAY_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class Replayer:
    def __init__(self, mcap, topics: set[str]):
        self.stopped = False
        signal.signal(signal.SIGINT, self._stop)  # before rclpy.init: no window without them
        signal.signal(signal.SIGTERM, self._stop)
        use_fastdds_profile()
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('replay')
        self.publishers = {}
        for channel in mcap.channels.values():
            if channel.topic not in topics or channel.id in self.publishers:
                continue
            package, name = split_type_name(mcap.type_of(channel))
            message_type = getattr(importlib.import_module(f'{package}.msg'), name)
            self.publishers[channel.id] = self.node.create_publisher(
                message_type, channel.topic, qos_from_channel(channel.metadata)
            )

    def _stop(self, *_):
        self.stopped = True

    def wait_for_subscribers(self, count: int, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while count and not self.stopped and time.monotonic() < deadline:
            if all(p.get_subscription_count() >= count for p in self.publishers.values()):
                time.sleep(0.3)  # matched: let the reliable handshake finish both ways
                return
            time.sleep(0.01)

    def play(self, messages, rate: float) -> dict:
        first = messages[0].log_time
        start = time.monotonic()
        lateness = []
        published = 0
        for message in messages:
            if self.stopped:
                break
            target = start + (message.log_time - first) * 1e-9 / rate
            delay = target - time.monotonic()
            if delay > 0.002:
                time.sleep(delay - 0.001)
            while (
                time.monotonic() < target
            ):  # the last millisecond spun: sleep() overshoots by ~100 us
                pass
            self.publishers[message.channel_id].publish(message.data)
            lateness.append(time.monotonic() - target)
            published += 1
        late = np.array(lateness) * 1e6 if lateness else np.zeros(1)
        return {
            'published': published,
            'wall_s': time.monotonic() - start,
            'late_median_us': float(np.median(late)),
            'late_max_us': float(late.max()),
        }

    def close(self) -> None:
        # A reliable writer that goes away takes its undelivered samples with it: wait
        # (bounded) until the subscribers acknowledged everything.
        from rclpy.duration import Duration

        for publisher in self.publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=10))
        self.node.destroy_node()
        rclpy.try_shutdown()
