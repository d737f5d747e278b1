# Simulator node parameters. scenario, vehicle, duration come from the bringup.
/**/simulator:
  ros__parameters:
    period: 0.01
    substeps: 2
    mode: lockstep
    watchdog_timeout: 10.0
    fault_timeout: 10.0
    noise:
      pressure: 20.0
      attitude: 0.002
      gyro: 0.002
      accel: 0.02
    buoyancy_offset: 0.0
    damping_scale:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    added_mass_scale: 1.0
    fail_thruster: -1
