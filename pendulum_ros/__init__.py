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
Pendulum_ros: the sensor-denied inverted pendulum benchmark as ROS 2 software.

After T. L. Mohren, T. L. Daniel and S. L. Brunton, "Learning Precisely Timed
Feedforward Control of the Sensor-Denied Inverted Pendulum", IEEE Control
Systems Letters, 2020.

``pendulum_ros.core`` holds the physics, sensing, controllers and simulators and
imports nothing from ROS; the ROS 2 nodes are thin wrappers around it.
"""

__version__ = '0.1.0'
