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
Runs recorded as MCAP (ROS 2 profile), read back, replayed and plotted.

ROS-free apart from :mod:`.schema`'s ament-index lookup of installed ``.msg``
files; the recorder node and the replay publisher live in ``nodes/`` and
``cli/replay.py``. Format choices and timestamps: docs/recording.md.

| module      | what                                                               |
|-------------|--------------------------------------------------------------------|
| ``schema``  | complete ros2msg definition text of a type, as rosbag2 writes it    |
| ``mcap``    | the MCAP container writer: chunked, zstd, indexed, summary          |
| ``reader``  | MCAP reader with crash recovery, one clear error for bad files      |
| ``cdr``     | CDR decoder built from a ros2msg schema (no generated code needed)  |
| ``bag``     | rosbag2 folder layout: ``<run>/<run>_0.mcap`` + ``metadata.yaml``   |
| ``run``     | a recorded run as arrays: samples, truth, commands, firings         |
| ``figures`` | Fig. 4 and the phase portrait from a run                            |
"""
