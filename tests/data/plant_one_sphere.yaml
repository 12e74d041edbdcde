# Plant-only scenario for the plant tests: one flight sphere near the centre of the ISS volume.
format: spheres/1
name: plant-one-sphere
testbed: iss
vehicle: flight
simulation: {seed: 7, gravity: zero}
spheres:
  - id: 1
    true_initial_state: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
