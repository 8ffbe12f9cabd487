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
A stand-in graph for the recorder tests and bench: JointState at a rate plus a slow String topic.

Run as a process: ``python test/recording_publisher.py RATE_HZ DURATION_S [WAIT_FOR_SUBSCRIBERS]``.
Waits until every publisher is matched (the recorder is there), publishes
``/joint_states`` (position = sample index, stamp = publish time) at RATE_HZ on a
wall-clock schedule and ``/chatter`` at 10 Hz, then prints one line:
``published /joint_states N /chatter M`` and exits.
"""

import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String


def main() -> int:
    rate, duration = float(sys.argv[1]), float(sys.argv[2])
    wait_for = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    rclpy.init()
    node = rclpy.create_node('recording_publisher')
    # Deep enough that a recorder lagging on a loaded machine never has unacknowledged
    # samples overwritten (keep-last would drop them: a loss the recorder is not to blame for).
    qos = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)
    joints = node.create_publisher(JointState, '/joint_states', qos)
    chatter = node.create_publisher(String, '/chatter', qos)
    deadline = time.monotonic() + 20.0
    while min(joints.get_subscription_count(), chatter.get_subscription_count()) < wait_for:
        if time.monotonic() > deadline:
            print('publisher: no subscriber matched', flush=True)
            return 1
        time.sleep(0.01)
    time.sleep(0.3)  # matched both ways: the reliable handshake is done
    print('publisher: start', flush=True)
    period = 1.0 / rate
    steps = int(round(duration * rate))
    start = time.monotonic()
    sent_joints = sent_chatter = 0
    message = JointState(name=['pendulum_joint'], position=[0.0], velocity=[0.0], effort=[0.0])
    for k in range(steps):
        target = start + k * period
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        now = node.get_clock().now().nanoseconds
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(now, 1_000_000_000)
        message.position[0] = float(k)
        message.velocity[0] = k * 1e-3
        joints.publish(message)
        sent_joints += 1
        if k % max(1, int(rate / 10)) == 0:
            chatter.publish(String(data=f'sample {k}'))
            sent_chatter += 1
    # Exit only once the subscribers acknowledged everything: a reliable writer that
    # goes away first takes its undelivered samples with it.
    for publisher in (joints, chatter):
        publisher.wait_for_all_acked(Duration(seconds=30))
    print(f'published /joint_states {sent_joints} /chatter {sent_chatter}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
