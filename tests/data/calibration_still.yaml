# A "survey" that cannot calibrate anything: the sphere holds one pose for 60 s.
# Every beacon is heard, but from one place only: its range and its timing offset are one unknown.
format: spheres/1
name: calibration-still
testbed: iss
vehicle: flight
plugins: []
simulation: {seed: 3, duration_limit: 120, gravity: zero, true_testbed: iss_misplaced}
pads: {global_rate: 8}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 2.0, cmd: enable}
  - {at: 5.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    pads_master: true
    true_initial_state: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
    init: {position: [1.0, 1.0, 1.0], velocity: [0, 0, 0], quaternion: [0, 0, 0, 1], rate: [0, 0, 0],
           control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: hold still
            sequence:
              - regulate_specified: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 60.0}
