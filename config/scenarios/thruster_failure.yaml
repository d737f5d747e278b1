# Beyond the paper: the forward vertical thruster (index 3, v_fwd) has failed; the allocator
# excludes it and the remaining thrusters carry the wrench.
name: thruster_failure
vehicle: leonard
duration: 60.0
seed: 5
initial: {z: 0.3, psi_deg: 0.0}
failed_thrusters: [3]
reference:
  z: {type: waypoints, times: [0, 10, 25, 40, 55], values: [0.3, 0.3, 0.8, 0.8, 0.5]}
  psi: {type: sinusoid, offset_deg: 0.0, amplitude_deg: 45.0, period: 30.0}
