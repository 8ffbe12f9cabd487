# Feedforward protocol table of pendulum_ros (see pendulum_ros/core/protocols.py).
# v_min, v_max: |theta'| at the decision boundary, rad/s; t1: delay after the
# crossing, s; tau: burn duration, s (torque -u_max sign(theta'_0)).
format: pendulum_ros/protocol_table/1
source: pendulum-ros minimal-set --objective margin --count 11 --v-max 6.06 --timing-margin 0.002 --grid-step 0.01 (1 ms burn cells, both directions)
protocols:
  - {name: U0, v_min: 0.0, v_max: 1.78, t1: 0.0, tau: 0.0}
  - {name: U1, v_min: 1.78, v_max: 2.79, t1: 0.0005, tau: 0.254}
  - {name: U2, v_min: 2.79, v_max: 3.51, t1: 0.0005, tau: 0.372}
  - {name: U3, v_min: 3.51, v_max: 4.07, t1: 0.0005, tau: 0.451}
  - {name: U4, v_min: 4.07, v_max: 4.51, t1: 0.0005, tau: 0.517}
  - {name: U5, v_min: 4.51, v_max: 4.87, t1: 0.0005, tau: 0.578}
  - {name: U6, v_min: 4.87, v_max: 5.17, t1: 0.0005, tau: 0.641}
  - {name: U7, v_min: 5.17, v_max: 5.43, t1: 0.0005, tau: 0.709}
  - {name: U8, v_min: 5.43, v_max: 5.66, t1: 0.0005, tau: 0.79}
  - {name: U9, v_min: 5.66, v_max: 5.87, t1: 0.0405, tau: 0.945}
  - {name: U10, v_min: 5.87, v_max: 6.06, t1: 0.0005, tau: 1.057}
