# Beyond the paper: a Gauss-Markov ocean current around 0.15 m/s from 30 deg.
name: current
vehicle: leonard
duration: 60.0
seed: 4
initial: {z: 0.3, psi_deg: 0.0}
reference:
  z: {type: waypoints, times: [0, 10, 25, 40, 55], values: [0.3, 0.3, 0.8, 0.8, 0.5]}
  psi: {type: sinusoid, offset_deg: 0.0, amplitude_deg: 45.0, period: 30.0}
disturbance:
  current: {speed: 0.15, direction_deg: 30.0, mu: 0.05, sigma: 0.02, min: 0.0, max: 0.4}
