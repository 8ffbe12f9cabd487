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
Thin rclpy nodes over the ROS-free core; topic contract in docs/graph.md.

| module         | executable  | role                                                    |
|----------------|-------------|---------------------------------------------------------|
| ``plant``      | plant       | integrates the pendulum, senses, owns /clock (lockstep) |
| ``feedback``   | feedback    | saturated -Kx on every sample (zero outside the region) |
| ``feedforward``| feedforward | boundary crossing -> protocol -> burn on rclpy timers   |
| ``learner``    | learner     | online exploration that fills the protocol table        |
| ``monitor``    | monitor     | prints what happened (reads ground truth: not in loop)  |
| ``recorder``   | recorder    | every topic, raw CDR, to an MCAP run folder             |

What they share, one module per job: ``qos`` (the QoS profiles; topic names are in
``core.topics``), ``messages`` (samples in, the JointTrajectory command codec),
``events`` (firings, tables and trials as DiagnosticArray), ``parameters``
(descriptors, validation), ``lifecycle`` (a node process's start and stop),
``participant`` (the controllers' start-up handshake and sample fast path),
``timers`` (deadline timers on ROS time) and ``rclpy_adapter``, the one module
that uses rclpy internals. The plant's loops are ``plant_lockstep`` and
``plant_realtime``, their shared start ``plant_start``; ``plant_parameters``,
``learner_parameters`` and ``learner_tables`` hold the rest of those two nodes;
``recorded_topics`` and ``replayer`` serve the recorder and ``pendulum-ros replay``.
"""
