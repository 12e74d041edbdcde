format: spheres/1
name: plant-lab
testbed: lab
vehicle: flight
simulation: {seed: 3, gravity: lab}
spheres:
  - id: 1
    true_initial_state: {position: [0.6, 0.6, 0.3], quaternion: [0, 0, 0, 1]}
