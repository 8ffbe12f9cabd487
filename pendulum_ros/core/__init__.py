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
The ROS-free core of pendulum_ros: numpy, scipy and PyYAML only.

| module        | what it holds                                                  |
|---------------|----------------------------------------------------------------|
| ``params``    | :class:`PendulumParams` (SI units, paper defaults, validated)  |
| ``dynamics``  | equation of motion, energy, RK4 step (scalar or batch)         |
| ``sensing``   | the visible window, ``observe``, boundary-crossing estimation  |
| ``feedback``  | saturated -Kx, the feedback region, basin measurement          |
| ``protocols`` | protocol tables: validation, YAML load/save                    |
| ``controller``| Algorithm 1: feedforward trigger, hybrid controller, modes     |
| ``simulator`` | the in-process reference simulator                             |
| ``evaluate``  | batch one-trip evaluation of many protocols at once            |

Nothing here imports rclpy: the nodes in ``pendulum_ros.nodes`` wrap it.
"""
