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
Runs recorded as MCAP (ROS 2 profile): written, read back, and turned into arrays.

ROS-free apart from :mod:`.schema`'s ament-index lookup of installed ``.msg``
files; the recorder node and the replay publisher live in ``nodes/``, the
figures of a run in ``plotting/``. Format choices and timestamps:
docs/recording.md.

| module            | what                                                                  |
|-------------------|-----------------------------------------------------------------------|
| ``schema``        | complete ros2msg definition text of a type, as rosbag2 writes it      |
| ``mcap``          | our MCAP writer: chunks closed by size and age, crash safe            |
| ``bag``           | rosbag2 folder layout: ``<run>/<run>_0.mcap`` + ``metadata.yaml``     |
| ``reader``        | MCAP reader (``mcap`` library) with crash recovery, one clear error   |
| ``mcap_run``      | a file as read: channels, messages, how it ended (``Recovery``)       |
| ``cdr``           | the reference CDR decoder (``mcap_ros2``), from a file's own schema   |
| ``columns``       | fast path: many messages of one type straight into numpy columns      |
| ``run``           | a recorded run as arrays: samples, truth, commands, events, kicks     |
| ``events``        | firings (recorded or re-derived) and returns into view of a run       |
| ``learning``      | a learning session's trips, summary, table and learning curve         |
| ``command_check`` | the recorded commands checked against the core controllers            |
"""
