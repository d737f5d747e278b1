# Scenario 1 of the paper (section IV.A): nominal tracking of time-varying depth and yaw.
# The paper's references are not published; these stay inside its 4 x 4 x 1.2 m pool.
name: nominal
vehicle: leonard
duration: 60.0
seed: 1
initial: {z: 0.3, psi_deg: 0.0}
reference:
  z: {type: waypoints, times: [0, 10, 25, 40, 55], values: [0.3, 0.3, 0.8, 0.8, 0.5]}
  psi: {type: sinusoid, offset_deg: 0.0, amplitude_deg: 45.0, period: 30.0}
