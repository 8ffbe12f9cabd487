# A protocol table for the ROS graph tests: found here by a grid search with
# pendulum_ros.core.evaluate.evaluate_protocols (t1, tau in 0.01 s steps; every
# speed of 9 across each bin caught, least total cost). Independent of the shipped
# config/protocols.yaml, which the offline optimiser owns and may change.
format: pendulum_ros/protocol_table/1
source: test fixture, grid search over 0.01 s steps (test/data/catching_table.yaml)
protocols:
  - {name: U0, v_min: 0.0, v_max: 1.8, t1: 0.0, tau: 0.0}
  - {name: U1, v_min: 1.8, v_max: 2.2, t1: 0.47, tau: 0.04}
  - {name: U2, v_min: 2.2, v_max: 2.6, t1: 0.42, tau: 0.09}
  - {name: U3, v_min: 2.6, v_max: 3.0, t1: 0.44, tau: 0.14}
  - {name: U4, v_min: 3.0, v_max: 3.4, t1: 0.42, tau: 0.2}
  - {name: U5, v_min: 3.4, v_max: 3.8, t1: 0.29, tau: 0.28}
  - {name: U6, v_min: 3.8, v_max: 4.2, t1: 0.23, tau: 0.36}
  - {name: U7, v_min: 4.2, v_max: 4.6, t1: 0.17, tau: 0.45}
  - {name: U8, v_min: 4.6, v_max: 5.0, t1: 0.12, tau: 0.55}
