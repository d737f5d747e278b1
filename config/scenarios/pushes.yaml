# Scenario 3 of the paper: hard short pushes ("broomstick") while tracking.
name: pushes
vehicle: leonard
duration: 60.0
seed: 3
initial: {z: 0.3, psi_deg: 0.0}
reference:
  z: {type: waypoints, times: [0, 10, 25, 40, 55], values: [0.3, 0.3, 0.8, 0.8, 0.5]}
  psi: {type: sinusoid, offset_deg: 0.0, amplitude_deg: 45.0, period: 30.0}
disturbance:
  pushes:
    - {start: 15.0, duration: 0.4, force: [0.0, 0.0, 40.0], torque: [0.0, 0.0, 0.0], frame: world}
    - {start: 30.0, duration: 0.4, force: [0.0, 0.0, -40.0], torque: [0.0, 0.0, 6.0], frame: world}
    - {start: 45.0, duration: 0.4, force: [20.0, 0.0, 30.0], torque: [0.0, 0.0, -6.0], frame: body}
