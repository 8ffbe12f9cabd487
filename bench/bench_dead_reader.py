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
What a reader killed without a goodbye costs the writer it read from, per Fast DDS profile.

A publisher (this process) writes two JointState topics at 1 kHz with the plant's QoS
(ground truth: reliable depth 10000; sensor: reliable depth 1000) to a subscriber process,
which is SIGKILLed 4 s in. Printed: the publisher's CPU time per 1000 publishes of both
topics in each 2 s of the run, for the shipped profile (config/fastdds.xml) and for Fast
DDS's defaults with the old 0.1 s heartbeat only (the profile before the 2 s lease).
CPU time, not wall time: the machine's load changes it little. No asserts.
Run: source scripts/env.sh; python bench/bench_dead_reader.py
"""

import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
HEARTBEAT_ONLY = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
<data_writer profile_name="w" is_default_profile="true"><times><heartbeatPeriod>
<sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times></data_writer>
</profiles></dds>
"""
SECONDS, KILL_AT, PHASE = 16.0, 4.0, 2.0


def subscriber() -> None:
    from pendulum_ros.nodes import qos
    import rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node('dead_reader')
    node.create_subscription(JointState, '/bench/truth', lambda m: None, qos.GROUND_TRUTH_QOS)
    node.create_subscription(JointState, '/bench/sensor', lambda m: None, qos.SENSOR_QOS)
    rclpy.spin(node)


def publisher() -> list[float]:
    """Return the CPU ms per 1000 publish pairs in each PHASE s (the reader dies at KILL_AT)."""
    from pendulum_ros.nodes import qos
    import rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node('writer')
    truth = node.create_publisher(JointState, '/bench/truth', qos.GROUND_TRUTH_QOS)
    sensor = node.create_publisher(JointState, '/bench/sensor', qos.SENSOR_QOS)
    reader = subprocess.Popen([sys.executable, __file__, 'subscriber'])
    while truth.get_subscription_count() < 1 or sensor.get_subscription_count() < 1:
        time.sleep(0.01)
    message = JointState(name=['j'], position=[0.0], velocity=[0.0], effort=[0.0])
    start = next_tick = time.monotonic()
    cpu, count = {}, {}
    while (now := time.monotonic()) - start < SECONDS:
        truth.publish(message)
        sensor.publish(message)
        phase = int((now - start) // PHASE)
        cpu.setdefault(phase, time.process_time())
        count[phase] = count.get(phase, 0) + 1
        if reader.poll() is None and now - start > KILL_AT:
            reader.kill()
        next_tick += 0.001
        time.sleep(max(0.0, next_tick - time.monotonic()))
    reader.wait()
    node.destroy_node()
    rclpy.shutdown()
    phases = sorted(cpu)
    return [(cpu[b] - cpu[a]) * 1e6 / count[a] for a, b in zip(phases, phases[1:])]


def main() -> None:
    if sys.argv[1:] == ['subscriber']:
        subscriber()
        return
    if sys.argv[1:] == ['publisher']:
        print(' '.join(f'{ms:.0f}' for ms in publisher()))
        return
    with tempfile.TemporaryDirectory() as folder:
        old = Path(folder) / 'heartbeat_only.xml'
        old.write_text(HEARTBEAT_ONLY)
        print(
            f'CPU ms per 1000 publish pairs, per {PHASE:g} s; '
            f'the reader is killed at {KILL_AT:g} s'
        )
        for name, profile in (
            ('heartbeat only (20 s lease)', old),
            ('config/fastdds.xml (2 s lease)', ROOT / 'config' / 'fastdds.xml'),
        ):
            env = {**os.environ, 'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile)}
            done = subprocess.run(
                [sys.executable, __file__, 'publisher'], env=env, capture_output=True, text=True
            )
            print(f'  {name:32s} {done.stdout.strip()}')


if __name__ == '__main__':
    main()
