# PADS tests: one flight sphere drifting at 2 cm/s while spinning at 10°/s about its body z axis
# (its minor principal axis: a steady, torque-free spin), no thrusters. Moves 0.6 m in 30 s.
format: spheres/1
name: pads-drift
testbed: iss
vehicle: flight
simulation: {seed: 11, gravity: zero}
spheres:
  - id: 1
    true_initial_state:
      position: [0.70, 1.05, 0.95]
      velocity: [0.02, -0.005, 0.003]
      quaternion: [0.2, -0.3, 0.1, 0.927362]
      rate: [0.0, 0.0, 0.174533]
