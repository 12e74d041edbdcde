# Three-sphere formation (this project's design, in the spirit of 4.4.2): three spheres on a 0.4 m
# circle about the volume's centre, 120 degrees apart. Sphere 1 leads (PADS master) and shares its
# state; spheres 2 and 3 track it with circle_z_lag at 2π/3 and 4π/3.
#   maneuver 1: everyone reaches their starting point; wait_for_all synchronises the start.
#   maneuver 2: half a turn (30 s of a 60 s period). The leader ends it and tells the others with
#               send_terminate (terminate_commanded on their side), all switching 0.5 s later.
#   maneuver 3: everyone holds their new place; when the leader has held for 3 s it ends the test
#               for everybody with force_terminate.
format: spheres/1
name: example3-triangle
testbed: iss
vehicle: flight
plugins: []
simulation: {seed: 3, duration_limit: 400, gravity: zero}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 2.0, cmd: enable}
  - {at: 5.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    pads_master: true
    true_initial_state: {position: [1.38, 1.02, 1.0], quaternion: [0, 0, 1, 0]}
    init: {control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: leader to start
            sequence:
              - telemetry: {to: [2, 3]}
              - regulate_polar: {radius: 0.4, angle: 0.0, center: [1.0, 1.0, 1.0], quaternion: [0, 0, 1, 0]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_vel: {threshold: 0.005, hold_time: 2.0}
              - wait_for_all: {delay: 1.0}
          - name: leader half turn
            sequence:
              - telemetry: {to: [2, 3]}
              - circle_z: {radius: 0.4, center: [1.0, 1.0, 1.0], start_angle: 0.0, period: 60.0}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 30.0}
              - send_terminate: {sphere: 2, maneuver: next, delay: 0.5, when: terminate}
              - send_terminate: {sphere: 3, maneuver: next, delay: 0.5, when: terminate}
              - delay_termination: {delay: 0.5}
          - name: leader hold
            sequence:
              - telemetry: {to: [2, 3]}
              - regulate_polar: {radius: 0.4, angle: "${pi}", center: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_pos: {threshold: 0.02, hold_time: 3.0}
              - force_terminate: {sphere: 2, maneuver: next, delay: 0.0, when: terminate}
              - force_terminate: {sphere: 3, maneuver: next, delay: 0.0, when: terminate}
  - id: 2
    true_initial_state: {position: [0.82, 1.33, 1.0], quaternion: [0, 0, 0, 1]}
    init: {control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: follower 2 to start
            sequence:
              - regulate_polar: {radius: 0.4, angle: "${2*pi/3}", center: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_vel: {threshold: 0.005, hold_time: 2.0}
              - wait_for_all: {delay: 1.0}
          - name: follower 2 half turn
            sequence:
              - circle_z_lag: {radius: 0.4, center: [1.0, 1.0, 1.0], lag_angle: "${2*pi/3}", leader: 1}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_commanded: {}
          - name: follower 2 hold
            sequence:
              - regulate_polar: {radius: 0.4, angle: "${5*pi/3}", center: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 120.0}
  - id: 3
    true_initial_state: {position: [0.78, 0.68, 1.0], quaternion: [0, 0, 0, 1]}
    init: {control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: follower 3 to start
            sequence:
              - regulate_polar: {radius: 0.4, angle: "${4*pi/3}", center: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_vel: {threshold: 0.005, hold_time: 2.0}
              - wait_for_all: {delay: 1.0}
          - name: follower 3 half turn
            sequence:
              - circle_z_lag: {radius: 0.4, center: [1.0, 1.0, 1.0], lag_angle: "${4*pi/3}", leader: 1}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_commanded: {}
          - name: follower 3 hold
            sequence:
              - regulate_polar: {radius: 0.4, angle: "${pi/3}", center: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 120.0}
