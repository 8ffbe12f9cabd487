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
The node graph's names: its topics and its one joint (strings only, no ROS).

One definition for every layer that speaks of the graph: the nodes publish and
subscribe these, the recording layer finds them in a run. Message types and QoS
are the nodes' business (pendulum_ros.nodes); docs/graph.md has the table.
"""

from __future__ import annotations

JOINT_NAME = 'pendulum_joint'  # the one joint of every JointState and JointTrajectory

JOINT_STATES_TOPIC = '/joint_states'  # sensor_msgs/JointState, only while visible
GROUND_TRUTH_TOPIC = '/pendulum/ground_truth'  # the plant's true state, for recorders only
KICK_TOPIC = '/pendulum/kick'  # std_msgs/Float64 rad/s: a disturbance asked for at run time
DISTURBANCE_TOPIC = '/pendulum/disturbance'  # JointState: each kick as the plant applied it
EVENTS_TOPIC = '/pendulum/feedforward/events'  # DiagnosticArray: one per firing
LEARNER_EVENTS_TOPIC = '/pendulum/learner/events'  # DiagnosticArray: one per trial
TABLE_TOPIC = '/pendulum/protocol_table'  # std_msgs/String: the table in force, as YAML
CLOCK_TOPIC = '/clock'  # rosgraph_msgs/Clock: sim time, published by the lockstep plant
WORLD_TOPIC = '/pendulum/world'  # std_msgs/String: the plant's uncertainty settings, as YAML
MARKERS_TOPIC = '/pendulum/markers'  # visualization_msgs/MarkerArray: the picture, 50 Hz
RUN_TOPIC = '/pendulum/run'  # std_msgs/String: the plant's tick 0 and the end of its run
COMMAND_PREFIX = '/pendulum/command/'  # + source: trajectory_msgs/JointTrajectory


def command_topic(source: str) -> str:
    """Return the topic on which controller ``source`` publishes its command."""
    return COMMAND_PREFIX + source


def command_source(topic: str) -> str | None:
    """Return the controller that publishes on ``topic``, or None for another topic."""
    return topic[len(COMMAND_PREFIX):] if topic.startswith(COMMAND_PREFIX) else None
