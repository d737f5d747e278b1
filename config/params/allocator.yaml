# Thrust allocator parameters.
/**/thrust_allocator:
  ros__parameters:
    vehicle: leonard
    wrench_timeout: 0.5
    failed_thrusters:
    - -1
    weights:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
