# PADS tests on the 1-g lab table: a sphere launched at 1 cm/s in +x, turning at 5°/s in yaw; the
# table's slope (testbed lab: 0.5 and −0.3 mrad) pulls it back towards −x and +y at ~5 and ~3 mm/s²,
# so it stays on the 1.25 m glass for the 15 s the tests fly.
format: spheres/1
name: pads-lab
testbed: lab
vehicle: flight
simulation: {seed: 3, gravity: lab}
spheres:
  - id: 1
    true_initial_state:
      position: [1.00, 0.30, 0.30]
      velocity: [0.01, 0.0, 0.0]
      quaternion: [0, 0, 0.258819, 0.965926]
      rate: [0.0, 0.0, 0.0872665]
