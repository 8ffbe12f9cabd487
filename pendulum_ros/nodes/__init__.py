"""Thin rclpy nodes over the ROS-free core; topic contract in docs/graph.md.

| module        | executable    | role                                                    |
|---------------|---------------|---------------------------------------------------------|
| ``plant``     | plant         | integrates the pendulum, senses, owns /clock (lockstep) |
| ``feedback``  | feedback      | saturated -Kx on every sample (zero outside the region) |
| ``feedforward``| feedforward  | boundary crossing -> protocol -> burn on rclpy timers   |
| ``monitor``   | monitor       | prints what happened (reads ground truth: not in loop)  |
"""
