# SCI example 1 (reference Section 4.4.1): a single sphere through a sequence of waypoints.
# The reference's gsp.c/maneuverlist.c as a maneuver table (docs/DESIGN.md §4). Distances in metres
# (the reference's 100 cm = 1.0 m). Gains are SI values tuned for the flight vehicle (the
# reference's 0.10/0.04 and 0.5/0.2 belong to its cm-based units); the deadband is its 15 ms.
format: spheres/1
name: example1-waypoints
testbed: iss
vehicle: flight
plugins: []
simulation: {seed: 1, duration_limit: 300, gravity: zero}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 2.0, cmd: enable}
  - {at: 5.0, cmd: begin_test, test: 1}
spheres:
  - id: 1                     # init_sphereID(SPHERE1); init_comm(TRUE, FALSE, FALSE)
    pads_master: true         # set_pads_master(SPHERE1)
    true_initial_state: {position: [0.95, 1.05, 1.0], quaternion: [0, 0, 0, 1]}
    # init_pos(100, 100, 100) cm, init_vel(0, 0, 0), init_quat(0, 0, 0, 1), init_rate(0, 0, 0);
    # ctrl.controlFrequency = 10
    init: {position: [1.0, 1.0, 1.0], velocity: [0, 0, 0], quaternion: [0, 0, 0, 1], rate: [0, 0, 0],
           control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          # case 1: go to the initial state and hold; ends when |position error| <= 2.0 cm for 3.0 s
          - name: go to initial state and hold
            sequence:
              - regulate_specified: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_pos: {threshold: 0.02, hold_time: 3.0}
          # case 2: turn 90 degrees about the global (and body) z axis; ends after 10.0 s. The
          # reference's text and comment say 90 degrees, but its code passes the quaternion
          # (0, 0, 1, 0), a half turn; the text (the stated intent) is followed here:
          # q = [0, 0, sin 45°, cos 45°].
          - name: rotate about z
            sequence:
              - regulate_specified: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0.7071067811865476, 0.7071067811865476]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 10.0}
          # case 3: translate to (110, 80, 90) cm; ends when |position error| <= 1.0 cm for 2.0 s,
          # which ends the test (*fTestDone = TRUE after the last maneuver)
          - name: translate to new position
            sequence:
              - regulate_specified: {position: [1.10, 0.80, 0.90], quaternion: [0, 0, 0.7071067811865476, 0.7071067811865476]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_pos: {threshold: 0.01, hold_time: 2.0}
