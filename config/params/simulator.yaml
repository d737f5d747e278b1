# Simulator node parameters. scenario, vehicle, duration come from the bringup. The sensor
# noise (noise.pressure, noise.attitude, noise.gyro, noise.accel) keeps the schema's defaults
# (auv_sim.plant.sensors.SensorNoise; `ros2 param describe /simulator noise.pressure`).
/**/simulator:
  ros__parameters:
    period: 0.01
    substeps: 2
    mode: lockstep
    watchdog_timeout: 10.0
    fault_timeout: 10.0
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
