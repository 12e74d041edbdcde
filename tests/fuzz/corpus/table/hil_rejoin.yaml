# HIL fault test (tests/hil_process/test_hil_faults.cpp): example 2's formation (config/tests/
# example2_formation.yaml) with a short ground script and duration limit, and a second power on at
# 6 s for a sphere whose executive was killed and restarted meanwhile.
format: spheres/1
name: hil-rejoin
testbed: iss
vehicle: flight
plugins: []
simulation: {seed: 2, duration_limit: 8, gravity: zero}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 1.0, cmd: enable}
  - {at: 1.5, cmd: begin_test, test: 1}
  - {at: 6.0, cmd: power_on}          # for a sphere that rejoined after its executive was restarted
spheres:
  - id: 1                     # leader: init_sphereID(SPHERE1); init_comm(TRUE, TRUE, FALSE)
    pads_master: true         # set_pads_master(SPHERE1) on both spheres
    true_initial_state: {position: [1.45, 1.05, 1.0], quaternion: [0, 0, 1, 0]}
    init: {control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - repeat: {for: k, count: 6}          # maneuvers 2k+1 and 2k+2
            maneuvers:
              # odd: reach the initial state with the standard gains, null residual velocity,
              # then wait until both spheres are ready
              - name: "leader regulate ${k + 1}"
                sequence:
                  - telemetry: {to: [2]}
                  - regulate_polar: {radius: 0.5, angle: 0.0, center: [1.0, 1.0, 1.0], quaternion: [0, 0, 1, 0]}
                  - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
                  - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
                  - mix_simple: {min_pulse_ms: 15}
                  - terminate_hold_vel: {threshold: 0.005, hold_time: 2.0}
                  - wait_for_all: {delay: 1.0}
              # even: circle with the standard gains for one period
              - name: "leader circle ${k + 1}"
                sequence:
                  - telemetry: {to: [2]}
                  - circle_z: {radius: 0.5, center: [1.0, 1.0, 1.0], start_angle: 0.0, period: 72.0}
                  - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
                  - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
                  - mix_simple: {min_pulse_ms: 15}
                  - terminate_elapsed: {time: 72.0}
  - id: 2                     # follower: init_sphereID(SPHERE2)
    true_initial_state: {position: [0.55, 0.95, 1.0], quaternion: [0, 0, 0, 1]}
    init: {control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - repeat: {for: k, count: 6}
            maneuvers:
              - name: "follower regulate ${k + 1}"
                sequence:
                  - regulate_polar: {radius: 0.5, angle: "${pi}", center: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
                  - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
                  - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
                  - mix_simple: {min_pulse_ms: 15}
                  - terminate_hold_vel: {threshold: 0.004, hold_time: 3.0}
                  - wait_for_all: {delay: 1.0}
              # gsp.posGain = (maneuverNum/2 - 1) * DELTA_GAIN + FIRST_GAIN
              - name: "follower circle, gain_pos ${0.4 * k}"
                sequence:
                  - circle_z_lag: {radius: 0.5, center: [1.0, 1.0, 1.0], lag_angle: "${pi}", leader: 1}
                  - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
                  - control_position_pd: {gain_pos: "${0.0 + 0.4 * k}", gain_vel: 4.0}
                  - mix_simple: {min_pulse_ms: 15}
                  - terminate_elapsed: {time: 72.0}
