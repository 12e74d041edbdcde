# Executive scenario: a target so close to the +x wall that the sphere leaves the test volume
# (its centre comes within a shell radius of the wall): the thrusters must be disabled at once.
format: spheres/1
name: exec-leave
testbed: iss
vehicle: flight
simulation: {seed: 6, duration_limit: 40, gravity: zero}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 0.5, cmd: enable}
  - {at: 2.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    pads_master: true
    true_initial_state: {position: [1.6, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
    init: {position: [1.6, 1.0, 1.0], control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: into the wall
            sequence:
              - regulate_specified: {position: [1.98, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 1.2, gain_vel: 3.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 30.0}
