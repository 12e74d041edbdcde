format: spheres/1
name: plant-three-spheres
testbed: iss
vehicle: flight
simulation: {seed: 11, gravity: zero}
spheres:
  - id: 1
    true_initial_state: {position: [0.7, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
  - id: 2
    true_initial_state: {position: [1.3, 1.0, 1.0], quaternion: [0, 0, 0.258819, 0.965926]}
  - id: 3
    true_initial_state: {position: [1.0, 1.4, 1.1], quaternion: [0, 0, 0, 1]}
