# MIT SSL laboratory: spheres on air carriages on a 1.25 m × 1.25 m glass table under 1 g
# (planar: x, y, yaw). The volume is the space above the table; beacons stand on its edges at
# two heights (this model's choice), pointing at the table's centre.
format: spheres-testbed/1
name: lab
gravity: lab
volume: {min: [0.0, 0.0, 0.0], max: [1.25, 1.25, 1.2]}   # m; the table occupies z = 0
temperature: 21.0
beacons:
  - {id: 1, position: [0.000, 0.000, 1.00], pointing: [0.554325, 0.554325, -0.620844], ping_delay: 0.010}
  - {id: 2, position: [1.250, 0.000, 0.60], pointing: [-0.669589, 0.669589, -0.321403], ping_delay: 0.022}
  - {id: 3, position: [1.250, 1.250, 1.00], pointing: [-0.554325, -0.554325, -0.620844], ping_delay: 0.034}
  - {id: 4, position: [0.000, 1.250, 0.60], pointing: [0.669589, -0.669589, -0.321403], ping_delay: 0.046}
  - {id: 5, position: [0.625, 0.000, 1.00], pointing: [0.000000, 0.666016, -0.745938], ping_delay: 0.058}
sphere_ping_delays: [0.070, 0.082, 0.094]
table:
  center_height: 0.30         # m: sphere centres ride this high above the glass
  carriage_mass: 2.0          # kg, air carriage with its own CO2 tanks
  carriage_inertia_z: 0.012   # kg m², about the vertical axis
  friction: 0.0002            # residual Coulomb coefficient of the air bearings
  tilt: [0.0005, -0.0003]     # rad, slope of the glass along x and y (it is never quite level)
# Ultrasound error model and radio channels as in iss.yaml: plant only (src/plant/hardware_model.cpp,
# scenario.cpp); core's testbed parser, the one flight code uses, skips both sections.
ultrasound:
  range_noise: 0.002
  bias_receiver_60deg: 0.010
  bias_transmitter_45deg: 0.003
  bias_per_meter: 0.001
  echo_rate: 0.02
  echo_extra_path: [0.2, 1.5]
  receiver_cone: 1.308997
  transmitter_cone: 1.396263
radio:
  sts: {latency: 0.002, bandwidth: 7200.0, loss: 0.0, token_slot: 0.005, header_bytes: 8, queue_capacity: 64}
  stl: {latency: 0.002, bandwidth: 7200.0, loss: 0.0, token_slot: 0.005, header_bytes: 8, queue_capacity: 64}
