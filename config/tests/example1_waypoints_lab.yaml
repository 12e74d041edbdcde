# SCI example 1 (4.4.1) on the 1-g laboratory table (config/testbeds/lab.yaml): planar, so the
# waypoints keep z at the table's centre height (0.30 m) and the turn is about z. Same modules and
# terminators as example1_waypoints.yaml; the translation is (+10, −15) cm. The position gains are
# higher than on the ISS: the carriage adds 2 kg, and the table tilt and air-bearing friction are
# constant disturbances a PD law answers with an offset (gain 12 N/m keeps it near 2 mm).
format: spheres/1
name: example1-waypoints-lab
testbed: lab
vehicle: flight
plugins: []
simulation: {seed: 1, duration_limit: 300, gravity: lab}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 2.0, cmd: enable}
  - {at: 5.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    pads_master: true
    true_initial_state: {position: [0.58, 0.64, 0.30], quaternion: [0, 0, 0, 1]}
    init: {position: [0.60, 0.60, 0.30], quaternion: [0, 0, 0, 1], control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: go to initial state and hold
            sequence:
              - regulate_specified: {position: [0.60, 0.60, 0.30], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 12.0, gain_vel: 13.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_pos: {threshold: 0.02, hold_time: 3.0}
          - name: rotate 90 degrees about z
            sequence:
              - regulate_specified: {position: [0.60, 0.60, 0.30], quaternion: [0, 0, 0.7071067811865476, 0.7071067811865476]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 12.0, gain_vel: 13.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_elapsed: {time: 10.0}
          - name: translate to new position
            sequence:
              - regulate_specified: {position: [0.70, 0.45, 0.30], quaternion: [0, 0, 0.7071067811865476, 0.7071067811865476]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 12.0, gain_vel: 13.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_pos: {threshold: 0.01, hold_time: 2.0}
