# PADS tests: two flight spheres 0.6 m apart whose inter-sphere transmitters (face +x) face each
# other (sphere 2 is turned 180° about z), both at rest.
format: spheres/1
name: pads-two-spheres
testbed: iss
vehicle: flight
simulation: {seed: 5, gravity: zero}
spheres:
  - id: 1
    true_initial_state: {position: [0.70, 1.00, 1.00], quaternion: [0, 0, 0, 1]}
  - id: 2
    true_initial_state: {position: [1.30, 1.00, 1.00], quaternion: [0, 0, 1, 0]}
