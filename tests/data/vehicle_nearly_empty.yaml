# SPHERES flight (ISS) sphere. Geometry from the reference, Table 2.3 (cm converted to m);
# thruster pairs (i, i+6), Eqs. 2.16–2.21. Every value is SI.
format: spheres-vehicle/1
name: flight
geometry: flight
mass: 3.6                   # kg, wet (Fig. 2-1 caption)
# Principal inertia about the centre of mass. The reference prints none; these are the published
# order-of-magnitude values for a SPHERES flight unit, deliberately asymmetric (Ixx ≠ Iyy ≠ Izz).
inertia: [[0.0230, 0.0, 0.0], [0.0, 0.0242, 0.0], [0.0, 0.0, 0.0214]]   # kg m^2
center_of_mass: [0.0, 0.0, 0.0]   # m, body frame; 2.3.3 discusses the effect of an offset
shell_diameter: 0.21        # m (Fig. 2-1 caption)
propellant:
  initial_mass: 0.002       # kg: a nearly empty tank (tests: a run that runs dry)
  specific_impulse: 45.0    # s, cold CO2 (order of magnitude; Chen [5] characterises it)
  # The CO2 tank (2.1.1 says only "a tank containing liquid CO2 propellant"; the reference gives
  # no geometry, so this is the model's assumption): the propellant fills a cylinder along the
  # body z axis with uniform density, its centre fixed, its inertia shrinking with its mass.
  # Bore 45 mm and length 160 mm give 0.254 L, which holds the 0.172 kg above at the 0.68 kg/L
  # fill density of CO2 cylinders; the centroid 15 mm below the geometric centre is this model's
  # choice (no published figure). The dry vehicle is mass/inertia/center_of_mass above minus this
  # full cylinder, so the centre of mass moves +0.75 mm along z and Ixx, Iyy, Izz drop 1.9, 1.8, 0.2 %
  # as the tank empties (src/plant/README.md).
  tank: {center: [0.0, 0.0, -0.015], axis: [0, 0, 1], radius: 0.0225, length: 0.160}
thrusters:
  thrust: 0.097             # N steady state (Fig. 2-2: 0.097 N at 32.25 psig)
  solenoid_delay: 0.005     # s, τ (Section 2.2)
  rise_time: 0.0008         # s, "< 1 ms rise time" (Section 2.2)
  table:                    # Table 2.3: position [m], force direction on the sphere (body frame)
    - {id: 1,  position: [-0.052,  0.000,  0.097], direction: [ 1,  0,  0]}
    - {id: 2,  position: [-0.052,  0.000, -0.097], direction: [ 1,  0,  0]}
    - {id: 3,  position: [ 0.097, -0.052,  0.000], direction: [ 0,  1,  0]}
    - {id: 4,  position: [-0.097, -0.052,  0.000], direction: [ 0,  1,  0]}
    - {id: 5,  position: [ 0.000,  0.097, -0.052], direction: [ 0,  0,  1]}
    - {id: 6,  position: [ 0.000, -0.097, -0.052], direction: [ 0,  0,  1]}
    - {id: 7,  position: [ 0.052,  0.000,  0.097], direction: [-1,  0,  0]}
    - {id: 8,  position: [ 0.052,  0.000, -0.097], direction: [-1,  0,  0]}
    - {id: 9,  position: [ 0.097,  0.052,  0.000], direction: [ 0, -1,  0]}
    - {id: 10, position: [-0.097,  0.052,  0.000], direction: [ 0, -1,  0]}
    - {id: 11, position: [ 0.000,  0.097,  0.052], direction: [ 0,  0, -1]}
    - {id: 12, position: [ 0.000, -0.097,  0.052], direction: [ 0,  0, -1]}
  pairs: [[1, 7], [2, 8], [3, 9], [4, 10], [5, 11], [6, 12]]   # Eqs. 2.16–2.21: f = f_first − f_second
# Ultrasonic receivers (Section 3.2.2: 24 on the flight sphere, four per face). Each face's sensor
# frame (Fig. 3-4) has u and v in the face plane and w = u × v the outward normal p; receiver
# positions are (u, v) from the face centre. The spacing is this model's choice (not printed).
receivers:
  layout: [[-0.025, -0.025], [0.025, -0.025], [-0.025, 0.025], [0.025, 0.025]]   # A, B, C, D
  faces:
    - {name: +x, center: [ 0.100, 0.0, 0.0], u: [0, 1, 0], v: [0, 0, 1]}
    - {name: -x, center: [-0.100, 0.0, 0.0], u: [0, 0, 1], v: [0, 1, 0]}
    - {name: +y, center: [0.0,  0.100, 0.0], u: [0, 0, 1], v: [1, 0, 0]}
    - {name: -y, center: [0.0, -0.100, 0.0], u: [1, 0, 0], v: [0, 0, 1]}
    - {name: +z, center: [0.0, 0.0,  0.100], u: [1, 0, 0], v: [0, 1, 0]}
    - {name: -z, center: [0.0, 0.0, -0.100], u: [0, 1, 0], v: [1, 0, 0]}
  transmitter_face: +x      # the single inter-sphere ranging transmitter (Section 3.2.2)
imu:                        # Section 3.2.1
  max_sample_rate: 100.0    # Hz
  gyro_range: 0.872664626   # rad/s = 50 deg/s (BEI Gyrochip II)
  # Accelerometers are parallel to the body axes but off-centre, so they sense ω×(ω×r) and ω̇×r.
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
