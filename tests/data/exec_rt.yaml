# Real-time scenario: a short hold-and-move test flown by the real-time scheduler (≈ 12 s wall).
format: spheres/1
name: exec-rt
testbed: iss
vehicle: flight
simulation: {seed: 8, duration_limit: 30, gravity: zero}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 0.3, cmd: enable}
  - {at: 1.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    pads_master: true
    true_initial_state: {position: [0.98, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
    init: {position: [1.0, 1.0, 1.0], control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: move
            sequence:
              - regulate_specified: {position: [1.1, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 1.2, gain_vel: 3.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 6.0}
