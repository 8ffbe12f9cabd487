# Feedforward protocol table of pendulum_ros (see pendulum_ros/core/protocols.py).
# v_min, v_max: |theta'| at the decision boundary, rad/s; t1: delay after the
# crossing, s; tau: burn duration, s (torque -u_max sign(theta'_0)).
format: pendulum_ros/protocol_table/1
source: pendulum-ros minimal-set --pool-step 0.05 --pool-max 6.15 --seed 0 --grid-step 0.01 --speed-margin 0.05 (greedy grouping, both directions)
protocols:
  - {name: U0, v_min: 0.0, v_max: 1.83, t1: 0.0, tau: 0.0}
  - {name: U1, v_min: 1.83, v_max: 2.57, t1: 0.536, tau: 0.083}
  - {name: U2, v_min: 2.57, v_max: 3.16, t1: 0.455, tau: 0.167}
  - {name: U3, v_min: 3.16, v_max: 3.66, t1: 0.376, tau: 0.252}
  - {name: U4, v_min: 3.66, v_max: 4.11, t1: 0.292, tau: 0.341}
  - {name: U5, v_min: 4.11, v_max: 4.51, t1: 0.213, tau: 0.432}
  - {name: U6, v_min: 4.51, v_max: 4.88, t1: 0.141, tau: 0.527}
  - {name: U7, v_min: 4.88, v_max: 5.26, t1: 0.039, tau: 0.64}
  - {name: U8, v_min: 5.26, v_max: 5.57, t1: 0.0, tau: 0.739}
  - {name: U9, v_min: 5.57, v_max: 5.87, t1: 0.0, tau: 0.865}
  - {name: U10, v_min: 5.87, v_max: 6.06, t1: 0.009, tau: 0.992}
