# HIL scenario that lasts: power on, enable, one test that holds a point for 600 s. In lockstep it
# flies for a few seconds of wall time, long enough that a participant started next to the
# session (the intruder of the security tests) is surely discovered while it flies.
format: spheres/1
name: hil-long-hold
testbed: iss
vehicle: flight
simulation: {seed: 7, duration_limit: 700, gravity: zero}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 1.0, cmd: enable}
  - {at: 5.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    pads_master: true
    true_initial_state: {position: [0.98, 1.02, 1.0], quaternion: [0, 0, 0, 1]}
    init: {position: [1.0, 1.0, 1.0], control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: hold
            sequence:
              - regulate_specified: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 1.2, gain_vel: 3.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 600.0}
