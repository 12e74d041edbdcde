# The ISS test volume as it really is: the beacons of iss.yaml as a crew would tape them,
# each 11-27 mm off its nominal spot (in the wall's plane, 1-2 mm proud of it), each pulse leaving
# 12-58 us after its slot (driver latency), and the cabin 1.5 degC warmer than planned. A table
# flies it with `simulation: {true_testbed: iss_misplaced}` while its flight software keeps
# `testbed: iss`; sphere_calibrate recovers it from a survey (config/tests/calibration_survey.yaml).
# The offsets have no net translation and no net rotation about the layout's centroid (sum d_j = 0,
# sum (t_j - centroid) x d_j = 0): the test-bed frame is defined by the beacons' centroid and
# orientation, which is also the gauge sphere_calibrate holds (src/estimation/calibration/README.md),
# so the plant's frame and the calibrated frame agree. Ultrasound and radio models: as iss.yaml.
format: spheres-testbed/1
name: iss_misplaced
gravity: zero
volume: {min: [0.0, 0.0, 0.0], max: [2.0, 2.0, 2.0]}   # m
temperature: 23.5            # °C cabin air; c = 331.3 √(1 + T/273.15) ≈ 345.4 m/s
# Each beacon pings ping_delay after the IR flash (Fig. 3-2). Slots 12 ms apart leave room for the
# longest flight (2.9 m ≈ 8.4 ms) so one beacon's pulses never overlap the next one's; the eight
# slots (five beacons, three spheres) end within the 125 ms period of 8 Hz global updates.
beacons:
  - {id: 1, position: [0.002000, 0.293077, 1.791029], pointing: [0.685189, 0.479632, -0.548151], ping_delay: 0.010, timing_offset: 0.000035}
  - {id: 2, position: [1.999000, 0.202044, 0.427260], pointing: [-0.707107, 0.565685, 0.424264], ping_delay: 0.022, timing_offset: 0.000012}
  - {id: 3, position: [1.003642, 1.998500, 1.882711], pointing: [0.000000, -0.743294, -0.668965], ping_delay: 0.034, timing_offset: 0.000058}
  - {id: 4, position: [0.183502, 1.815141, 0.001000], pointing: [0.529813, -0.529813, 0.662266], ping_delay: 0.046, timing_offset: 0.000021}
  - {id: 5, position: [1.811855, 0.991238, 1.998000], pointing: [-0.624695, 0.000000, -0.780869], ping_delay: 0.058, timing_offset: 0.000044}
sphere_ping_delays: [0.070, 0.082, 0.094]   # s, the inter-sphere transmitters of spheres 1, 2, 3
# Ultrasound error model (plant only: plant::UltrasoundModel, read by src/plant/hardware_model.cpp;
# core's testbed parser, the one flight code uses, skips it). Sources: σ = 2 mm per range and a bias of up to 10 mm at a
# receiver angle of 60° are the design figures of the SPHERES PADS (docs/DESIGN.md §6 defaults); the
# reference (3.3.2) says only that the bias depends on φ, ψ and range, so the forms are (1 − cos)
# laws and a small range-proportional term; echoes hit 2 % of receptions.
ultrasound:
  range_noise: 0.002          # m, 1σ
  bias_receiver_60deg: 0.010  # m at φ = 60°, ∝ (1 − cos φ)
  bias_transmitter_45deg: 0.003   # m at ψ = 45°, ∝ (1 − cos ψ)
  bias_per_meter: 0.001       # m per m of range
  echo_rate: 0.02             # fraction of receptions that arrive as a late echo
  echo_extra_path: [0.2, 1.5] # m of extra path, uniform
  receiver_cone: 1.308997     # rad = 75°: receivers hear nothing beyond this angle
  transmitter_cone: 1.396263  # rad = 80°
# Radio channels (Section 2.1.1; Saenz-Otero [21]): token ring among the participating units.
# Plant only (src/plant/scenario.cpp, radio.cpp); core's testbed parser skips it.
radio:
  sts: {latency: 0.002, bandwidth: 7200.0, loss: 0.0, token_slot: 0.005, header_bytes: 8, queue_capacity: 64}
  stl: {latency: 0.002, bandwidth: 7200.0, loss: 0.0, token_slot: 0.005, header_bytes: 8, queue_capacity: 64}
