# ISS test volume (Section 3.2.2, Fig. 3-1): a 2 m cube, origin at a corner, five ultrasonic
# beacons on its periphery. Beacon positions are this model's choice (the reference prints none):
# spread over five walls, not coplanar, each pointing at the volume's centre.
format: spheres-testbed/1
name: iss
gravity: zero
volume: {min: [0.0, 0.0, 0.0], max: [2.0, 2.0, 2.0]}   # m
temperature: 22.0            # °C cabin air; c = 331.3 √(1 + T/273.15) ≈ 344.5 m/s
# Each beacon pings ping_delay after the IR flash (Fig. 3-2). Slots 12 ms apart leave room for the
# longest flight (2.9 m ≈ 8.4 ms) so one beacon's pulses never overlap the next one's; the eight
# slots (five beacons, three spheres) end within the 125 ms period of 8 Hz global updates.
beacons:
  - {id: 1, position: [0.00, 0.30, 1.80], pointing: [0.685189, 0.479632, -0.548151], ping_delay: 0.010}
  - {id: 2, position: [2.00, 0.20, 0.40], pointing: [-0.707107, 0.565685, 0.424264], ping_delay: 0.022}
  - {id: 3, position: [1.00, 2.00, 1.90], pointing: [0.000000, -0.743294, -0.668965], ping_delay: 0.034}
  - {id: 4, position: [0.20, 1.80, 0.00], pointing: [0.529813, -0.529813, 0.662266], ping_delay: 0.046}
  - {id: 5, position: [1.80, 1.00, 2.00], pointing: [-0.624695, 0.000000, -0.780869], ping_delay: 0.058}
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
