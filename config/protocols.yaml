format: pendulum_ros/protocol_table/1
source: placeholder (no-burn only) until the interim search finishes
protocols:
  - {name: U0, v_min: 0.0, v_max: 1.8, t1: 0.0, tau: 0.0}
