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

"""The ROS side of ``pendulum-ros replay``: recorded topics' raw CDR published on schedule."""

from __future__ import annotations

import time

import numpy as np
import rclpy
from rclpy.duration import Duration

from .lifecycle import init_rclpy, stop_requested
from .recorded_topics import message_class, replay_qos

REPLAY_DEPTH = 1000  # publisher history: a listener that lags a little still gets everything


class Replayer:
    """Publishers for the recorded topics of one run; SIGINT/SIGTERM stop the replay."""

    def __init__(self, mcap, topics: set[str]):
        init_rclpy(own_signals=True)
        self.node = rclpy.create_node('replay')
        self.publishers = {}
        for channel in mcap.channels.values():
            if channel.topic not in topics or channel.id in self.publishers:
                continue
            self.publishers[channel.id] = self.node.create_publisher(
                message_class(mcap.type_of(channel)),
                channel.topic,
                replay_qos(channel.metadata, REPLAY_DEPTH),
            )

    @property
    def stopped(self) -> bool:
        """
        Return True once SIGINT or SIGTERM reached this process.

        Per process, not per replayer: signal handlers are the process's (the CLI
        makes one Replayer per process).
        """
        return stop_requested()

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
            # The last millisecond is spun: sleep() overshoots by about 100 us.
            while time.monotonic() < target:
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
        """Let the subscribers acknowledge everything (bounded), then shut rclpy down."""
        # A reliable writer that goes away takes its undelivered samples with it.
        for publisher in self.publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=10))
        self.node.destroy_node()
        rclpy.try_shutdown()
