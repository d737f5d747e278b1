# Scenario 2 of the paper: parametric uncertainty. Two floats add buoyancy (g(eta) changes)
# and a plastic sheet raises the yaw damping (D changes). The plant changes; the controller's
# nominal model does not.
name: parametric
vehicle: leonard
duration: 60.0
seed: 2
initial: {z: 0.3, psi_deg: 0.0}
reference:
  z: {type: waypoints, times: [0, 10, 25, 40, 55], values: [0.3, 0.3, 0.8, 0.8, 0.5]}
  psi: {type: sinusoid, offset_deg: 0.0, amplitude_deg: 45.0, period: 30.0}
disturbance:
  parametric:
    - {time: 0.0, set: {buoyancy_offset: 8.0, damping_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 2.5]}}
