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
A writer process to be killed: ``killed_writer.py FOLDER MESSAGES``.

Writes MESSAGES joint states in size-closed chunks (4 KiB), closes the last of
them, then 10 more into the open chunk; prints ``finished MESSAGES`` and waits on
stdin for SIGKILL. With MESSAGES 0 it only adds the topics (no chunk at all).
"""

from pathlib import Path
import sys

from pendulum_ros.recording.bag import RunWriter
from pendulum_ros.recording.mcap import ChunkPolicy
from recording_samples import joint_state_bytes

folder, finished = Path(sys.argv[1]), int(sys.argv[2])
run = RunWriter(folder, ChunkPolicy(max_bytes=4096, max_age=3600.0))
run.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
run.add_topic('/chatter', 'std_msgs/msg/String')
for k in range(finished):
    run.write('/joint_states', joint_state_bytes(k), k * 1_000_000, k * 1_000_000)
if finished:
    run.writer.flush_chunk()
    for k in range(finished, finished + 10):  # the open chunk, lost with the process
        run.write('/joint_states', joint_state_bytes(k), k * 1_000_000, k * 1_000_000)
print(f'finished {finished}', flush=True)
sys.stdin.read()
