# Physical, sensing, cost and control parameters of the benchmark, shared by
# every node (ros2 run ... --ros-args --params-file config/pendulum.yaml) and by
# the pendulum-ros tools. SI units; defaults are the paper's (Mohren, Daniel &
# Brunton 2020). Ranges and meanings: pendulum_ros/core/params.py.
/**:
  ros__parameters:
    mass: 1.0                  # kg
    length: 1.0                # m
    gravity: -10.0             # m/s^2 (negative: theta = 0 hangs down, pi is upright)
    max_torque: 3.0            # N m, |u| <= max_torque
    visible_half_width: 0.3    # rad, sensor sees |theta - pi| <= this
    energy_weight: 1.0         # Q in J = int(Q e^2 + R u^2) dt
    effort_weight: 100.0       # R
    control_period: 0.001      # s, integration step and zero-order hold
    feedback_gain_angle: 1000.0  # N m/rad, k1 (paper's printed K)
    feedback_gain_rate: 309.9    # N m s/rad, k2 (paper's printed K; 316.2 aligns the eigenvector, docs/feedback.md)
