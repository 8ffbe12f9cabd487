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
    # The uncertain world: how the plant differs from the model above (what the
    # controllers believe). Every field off by default: runs are then exactly the
    # noiseless, perfectly modelled pendulum. Units, ranges, meanings and the
    # random streams: pendulum_ros/core/uncertainty.py.
    uncertainty:
      seed: 0                          # one seed, one independent stream per effect
      sensor_noise_angle: 0.0          # rad, sigma of Gaussian noise on theta, [0, 1]
      sensor_noise_rate: 0.0           # rad/s, sigma on theta', [0, 10]
      sensor_noise_growth: 0.0         # 1/rad, sigmas times (1 + growth |theta - pi|), [0, 100]
      sensor_latency: 0.0              # s, delivery delay of a sample (stamped with its instant), [0, 1]
      sensor_jitter: 0.0               # s, extra delay uniform in [0, jitter], order kept, [0, 1]
      sensor_dropout: 0.0              # probability a sample is lost, [0, 1]
      actuator_delay: 0.0              # s, commands act later (whole control periods, up), [0, 1]
      actuator_gain: 1.0               # true N m per N m commanded, [0, 10]
      torque_noise: 0.0                # N m, sigma of Gaussian torque every tick, [0, 100]
      disturbance_torque: 0.0          # N m, sigma of the random torque out of view, [0, 100]
      disturbance_correlation_time: 0.1  # s, its correlation time (first-order filter), [0.001, 100]
      mass_ratio: 1.0                  # plant's true m / model's, [0.1, 10]
      length_ratio: 1.0                # plant's true l / model's, [0.1, 10]
      gravity_ratio: 1.0               # plant's true g / model's, [0.1, 10]
      friction: 0.0                    # N m s/rad, viscous friction torque -c theta', [0, 10]
