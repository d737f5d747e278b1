# Trajectory generator parameters.
/**/trajectory_generator:
  ros__parameters:
    period: 0.01
    window: 2.0
