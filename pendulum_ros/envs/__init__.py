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
The benchmark for reinforcement learning: Gymnasium environments (docs/gymnasium.md).

Importing this package registers ``SensorDeniedPendulum-v0`` (entry point
:class:`~pendulum_ros.envs.pendulum.SensorDeniedPendulumEnv`, vector entry point
:class:`~pendulum_ros.envs.vector.SensorDeniedPendulumVectorEnv`), so that::

    import gymnasium as gym
    env = gym.make('pendulum_ros.envs:SensorDeniedPendulum-v0')
    envs = gym.make_vec('pendulum_ros.envs:SensorDeniedPendulum-v0', num_envs=64)

work without further imports. ROS-free: only the core and Gymnasium.
"""

import gymnasium as gym

from .pendulum import ENV_ID, SensorDeniedPendulumEnv
from .policies import Algorithm1Policy, TablePolicy
from .protocol_choice import ProtocolChoice
from .vector import SensorDeniedPendulumVectorEnv

__all__ = [
    'Algorithm1Policy',
    'ENV_ID',
    'ProtocolChoice',
    'SensorDeniedPendulumEnv',
    'SensorDeniedPendulumVectorEnv',
    'TablePolicy',
]

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point='pendulum_ros.envs.pendulum:SensorDeniedPendulumEnv',
        vector_entry_point='pendulum_ros.envs.vector:SensorDeniedPendulumVectorEnv',
    )
