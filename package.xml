<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pendulum_ros</name>
  <version>0.1.0</version>
  <description>
    Sensor-denied inverted pendulum benchmark: a pendulum that is measured only
    inside a narrow window around upright, caught there by saturated state
    feedback and, everywhere else, driven by precisely timed bang-bang
    feedforward protocols that are chosen at the window exit and learned online.
    After Mohren, Daniel and Brunton, "Learning Precisely Timed Feedforward
    Control of the Sensor-Denied Inverted Pendulum", IEEE Control Systems
    Letters, 2020. A ROS-free core (simulator, optimisers, dynamic programming,
    learning) with thin rclpy nodes and MCAP recording.
  </description>
  <maintainer email="maintainers@users.noreply.pendulumros.example">pendulum_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- Supported: from a ROS 2 Jazzy install's own versions (Ubuntu 24.04: numpy 1.26.4,
       scipy 1.11.4, PyYAML 6.0.1, matplotlib 3.6.3) up to the newest tested (numpy 2.4,
       scipy 1.17, PyYAML 6.0.4, matplotlib 3.11); the suite runs at both ends
       (the default and the compat test environment, docs/compat.md). -->
  <exec_depend version_gte="1.26" version_lt="2.5">python3-numpy</exec_depend>
  <exec_depend version_gte="1.11" version_lt="1.18">python3-scipy</exec_depend>
  <exec_depend version_gte="6.0" version_lt="7">python3-yaml</exec_depend>
  <exec_depend version_gte="3.6" version_lt="3.12">python3-matplotlib</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
