"""The ROS-free core of pendulum_ros: numpy, scipy and PyYAML only.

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
