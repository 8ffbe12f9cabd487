# Feedforward protocol table of pendulum_ros (see pendulum_ros/core/protocols.py).
# v_min, v_max: |theta'| at the decision boundary, rad/s; t1: delay after the
# crossing, s; tau: burn duration, s (torque -u_max sign(theta'_0)).
format: pendulum_ros/protocol_table/1
source: 'interim: 41x41 grid search (t1, tau in 0..0.8 s, 0.02 s steps) with the batch evaluator over speeds 0.5..6.2 rad/s (0.025 steps), greedy longest-coverage grouping; superseded by pendulum-ros minimal-set'
protocols:
  - {name: U0, v_min: 0.0, v_max: 1.8, t1: 0.0, tau: 0.0}
  - {name: U1, v_min: 1.8, v_max: 2.9125, t1: 0.04, tau: 0.24}
  - {name: U2, v_min: 2.9125, v_max: 3.7625, t1: 0.06, tau: 0.36}
  - {name: U3, v_min: 3.7625, v_max: 4.4375, t1: 0.02, tau: 0.48}
  - {name: U4, v_min: 4.4375, v_max: 4.9625, t1: 0.04, tau: 0.56}
  - {name: U5, v_min: 4.9625, v_max: 5.4125, t1: 0.0, tau: 0.68}
  - {name: U6, v_min: 5.4125, v_max: 5.775, t1: 0.0, tau: 0.8}
