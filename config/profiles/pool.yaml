# Plant profile `pool`: LIRMM's Leonard (config/vehicles/leonard.yaml) in the paper's
# 4 x 4 x 1.2 m test tank. Leonard's hydrodynamic coefficients, thrusters and sensors are not
# published; each value below is Leonard's where known, else that of the nearest cited
# analogue, named (BlueROV2, T200 + Basic ESC, MS5837-30BA / ms5837-python, NAV440 AHRS), else
# an assumption with its reasoning. Table and sources: docs/realism.md. Keys are the fields of
# auv_sim.plant.realism.PlantProfile. ESC commands are normalised: u = (pwm - 1500 us) / 400 us.
name: pool
vehicle: leonard
source: "docs/realism.md"
# hydrodynamics, drawn per seed
added_mass_band: 0.5           # +-50 % per DOF, uniform: spread of two BlueROV2 identifications (H1)
damping_distribution: loguniform
linear_damping_band: 2.0794    # ln 8: factor log-uniform in [1/8, 8] per DOF (H2)
quadratic_damping_band: 2.0794 # ln 8 (H2)
r_g_band: [0.001, 0.001, 0.002]  # m, Leonard's BG 20 mm (assumption from trim, H3)
r_b_band: [0.001, 0.001, 0.002]  # m (H3)
buoyancy_range: [-2.0, 2.0]    # N added to B - W (assumption from ballast resolution, H4)
# thrusters (T200 + Basic ESC as the analogue)
deadband: 0.075                # 30 us of 400 us (T1)
curve_exponent: 1.3            # fit to a published 12 V T200 curve (T2)
esc_step: 0.0025               # 1 us of 400 us (T3)
thruster_delay: 0.03           # s (T4)
thruster_lag: 0.1              # s, the preset's estimate (assumption, T5)
deadband_compensation: false   # linear driver map, as ArduSub's AP_Motors6DOF (T6)
# sensors
pressure_step: 10.0            # Pa, 0.1 mbar output LSB (S1)
pressure_noise: 20.0           # Pa, 0.2 mbar RMS at OSR 8192 (S2)
pressure_period: 0.041         # s, ms5837-python read(): D1 then D2, 2 x 20.48 ms (S7)
pressure_latency: 0.033        # s, mid-D1 conversion to the end of read() (S8)
attitude_noise: 0.007          # rad, roll and pitch: < 0.4 deg of a NAV440 AHRS (S5)
heading_noise: 0.01745         # rad, < 1.0 deg rms magnetic heading of a NAV440 AHRS (S5)
gyro_noise: 0.00035            # rad/s, 4 mdps/sqrt(Hz) over 25 Hz (S3)
gyro_bias_walk: 0.0000388      # rad/s/sqrt(s) (S4)
sensor_delay: 0.02             # s, IMU latency (assumption, S6)
