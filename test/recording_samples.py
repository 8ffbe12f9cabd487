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

"""Sample runs for the recording tests: CDR made by rosbags, a run written, record framing."""

from pathlib import Path
import struct

import numpy as np
from pendulum_ros.recording.bag import RunWriter
from pendulum_ros.recording.mcap import ChunkPolicy
from rosbags.typesys import get_typestore, Stores

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)  # only to make test bytes, independently of rclpy


def joint_state_bytes(k: int) -> bytes:
    JointState = TYPESTORE.types['sensor_msgs/msg/JointState']
    Header = TYPESTORE.types['std_msgs/msg/Header']
    Time = TYPESTORE.types['builtin_interfaces/msg/Time']
    message = JointState(
        Header(Time(k // 1000, (k % 1000) * 1_000_000), ''),
        ['pendulum_joint'],
        np.array([float(k)]),
        np.array([k * 1e-3]),
        np.array([], dtype=float),
    )
    return bytes(TYPESTORE.serialize_cdr(message, 'sensor_msgs/msg/JointState'))


def string_bytes(text: str) -> bytes:
    return bytes(
        TYPESTORE.serialize_cdr(
            TYPESTORE.types['std_msgs/msg/String'](text), 'std_msgs/msg/String'
        )
    )


def write_run(
    folder: Path, samples: int = 3000, close: bool = True, policy: ChunkPolicy | None = None
) -> RunWriter:
    """Write joint states 1 ms apart and a string every 100th; unclosed: as SIGKILL leaves it."""
    run = RunWriter(folder, policy or ChunkPolicy(max_bytes=16 * 1024))
    run.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    run.add_topic('/chatter', 'std_msgs/msg/String')
    for k in range(samples):
        t = 1_000_000_000 + k * 1_000_000
        run.write('/joint_states', joint_state_bytes(k), t, t)
        if k % 100 == 0:
            run.write('/chatter', string_bytes(f'sample {k}'), t, t)
    if close:
        run.close()
    else:
        run.writer.flush_chunk()
    return run


def record_positions(data: bytes) -> list[tuple[int, int, int]]:
    """Return (opcode, start, end) of each top-level record, read from the framing alone."""
    position, found = 8, []
    while position + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, position)
        end = position + 9 + length
        if end > len(data):
            break
        found.append((opcode, position, end))
        if opcode == 0x02:  # footer
            break
        position = end
    return found
