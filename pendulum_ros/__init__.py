"""pendulum_ros: the sensor-denied inverted pendulum benchmark as ROS 2 software.

After T. L. Mohren, T. L. Daniel and S. L. Brunton, "Learning Precisely Timed
Feedforward Control of the Sensor-Denied Inverted Pendulum", IEEE Control
Systems Letters, 2020.

``pendulum_ros.core`` holds the physics, sensing, controllers and simulators and
imports nothing from ROS; the ROS 2 nodes are thin wrappers around it.
"""

__version__ = "0.1.0"
