# SPHERES prototype sphere (laboratory and KC-135). Geometry from the reference, Table 2.1 (cm
# converted to m); thruster pairs (i, i+1), Eqs. 2.6–2.11. Every value is SI.
format: spheres-vehicle/1
name: prototype
geometry: prototype
mass: 3.6                   # kg (the reference gives the flight wet mass only; same here)
inertia: [[0.0230, 0.0, 0.0], [0.0, 0.0242, 0.0], [0.0, 0.0, 0.0214]]   # kg m^2, as flight.yaml
center_of_mass: [0.0, 0.0, 0.0]
shell_diameter: 0.21
propellant:
  initial_mass: 0.172
  specific_impulse: 45.0
  tank: {center: [0.0, 0.0, -0.015], axis: [0, 0, 1], radius: 0.0225, length: 0.160}   # as flight.yaml (assumed)
thrusters:
  thrust: 0.097
  solenoid_delay: 0.005
  rise_time: 0.0008
  table:                    # Table 2.1 (thrusters on sloped panels)
    - {id: 1,  position: [ 0.019, -0.080, -0.080], direction: [-1,  0,  0]}
    - {id: 2,  position: [-0.019, -0.080, -0.080], direction: [ 1,  0,  0]}
    - {id: 3,  position: [-0.080, -0.019, -0.080], direction: [ 0,  1,  0]}
    - {id: 4,  position: [-0.080,  0.019, -0.080], direction: [ 0, -1,  0]}
    - {id: 5,  position: [ 0.080, -0.080,  0.019], direction: [ 0,  0, -1]}
    - {id: 6,  position: [ 0.080, -0.080, -0.019], direction: [ 0,  0,  1]}
    - {id: 7,  position: [ 0.080,  0.019,  0.080], direction: [ 0, -1,  0]}
    - {id: 8,  position: [ 0.080, -0.019,  0.080], direction: [ 0,  1,  0]}
    - {id: 9,  position: [-0.080,  0.080,  0.019], direction: [ 0,  0, -1]}
    - {id: 10, position: [-0.080,  0.080, -0.019], direction: [ 0,  0,  1]}
    - {id: 11, position: [ 0.019,  0.080,  0.080], direction: [-1,  0,  0]}
    - {id: 12, position: [-0.019,  0.080,  0.080], direction: [ 1,  0,  0]}
  pairs: [[1, 2], [3, 4], [5, 6], [7, 8], [9, 10], [11, 12]]   # Eqs. 2.6–2.11
# Three receivers per face (Section 3.3.2, Fig. 3-4): A at the sensor-frame origin, B a distance
# u along the u axis, C a distance v along the v axis (u = v = 0.04 m here).
receivers:
  layout: [[-0.020, -0.020], [0.020, -0.020], [-0.020, 0.020]]   # A, B, C
  faces:
    - {name: +x, center: [ 0.100, 0.0, 0.0], u: [0, 1, 0], v: [0, 0, 1]}
    - {name: -x, center: [-0.100, 0.0, 0.0], u: [0, 0, 1], v: [0, 1, 0]}
    - {name: +y, center: [0.0,  0.100, 0.0], u: [0, 0, 1], v: [1, 0, 0]}
    - {name: -y, center: [0.0, -0.100, 0.0], u: [1, 0, 0], v: [0, 0, 1]}
    - {name: +z, center: [0.0, 0.0,  0.100], u: [1, 0, 0], v: [0, 1, 0]}
    - {name: -z, center: [0.0, 0.0, -0.100], u: [0, 1, 0], v: [1, 0, 0]}
  transmitter_face: +x
imu:
  max_sample_rate: 100.0
  gyro_range: 0.872664626
  accelerometers:
    - {axis: [1, 0, 0], position: [ 0.030, -0.020,  0.010]}
    - {axis: [0, 1, 0], position: [-0.020,  0.035,  0.005]}
    - {axis: [0, 0, 1], position: [ 0.015,  0.020, -0.030]}
  gyros:
    - {axis: [1, 0, 0], position: [0.010, 0.010, 0.000]}
    - {axis: [0, 1, 0], position: [0.010, 0.010, 0.000]}
    - {axis: [0, 0, 1], position: [0.010, 0.010, 0.000]}
# How this unit deviates from the nominal model: plant only (plant::HardwareModel, read by
# src/plant/hardware_model.cpp); core's vehicle parser, the one flight code uses, skips this
# section, so flight code never sees it. Sources: accelerometer noise from the QA-T160's ~10 µg/√Hz over a 50 Hz band;
# gyro noise from the Gyrochip II's ~0.05 °/s/√Hz; biases and walks are this model's choice.
hardware_model:
  thrust_scatter: 0.02        # 1σ relative force error per thruster (fixed for a run)
  valve_fall_time: 0.0001     # s, the solenoid closes fast
  imu_sample_rate: 100.0      # Hz
  accel_noise: 7.0e-4         # m/s² 1σ per sample
  accel_bias: 5.0e-4          # m/s² 1σ turn-on bias
  accel_bias_walk: 2.0e-5     # m/s²/√s
  gyro_noise: 3.0e-3          # rad/s 1σ per sample
  gyro_bias: 2.0e-3           # rad/s 1σ turn-on bias
  gyro_bias_walk: 5.0e-5      # rad/s/√s
