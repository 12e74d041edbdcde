# Executive scenario: power off in the middle of a test, power on again, enable again.
format: spheres/1
name: exec-power
testbed: iss
vehicle: flight
simulation: {seed: 12, duration_limit: 12, gravity: zero}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 0.5, cmd: enable}
  - {at: 1.0, cmd: begin_test, test: 1}
  - {at: 4.0, cmd: power_off}
  - {at: 6.0, cmd: power_on}
  - {at: 8.0, cmd: enable}
spheres:
  - id: 1
    pads_master: true
    true_initial_state: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
    init: {position: [1.0, 1.0, 1.0], control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: push towards +y
            sequence:
              - regulate_specified: {position: [1.0, 1.5, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 1.2, gain_vel: 3.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 30.0}
