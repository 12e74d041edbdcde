# Beacon-calibration survey (docs/DESIGN.md §8): one sphere flies through the test volume for
# 10 minutes at 8 Hz global updates, turning to a new attitude at every waypoint so that every
# beacon reaches several faces from many places. The flight software estimates with the nominal
# layout (testbed: iss, as taped); the plant flies the layout as it really is (true_testbed). Record
# it and calibrate:
#   sphere_sim run config/tests/calibration_survey.yaml --record out/survey/log --out out/survey
#   sphere_calibrate out/survey/log --testbed iss --out out/survey/iss_calibrated.yaml --report out/survey/report
# 40 waypoints of 15 s: positions on a Lissajous figure inside [0.55, 1.45]^3 m (the sphere stays
# 0.45 m from the walls); attitudes a rotation of angle 1.4 + 1.05 sin(2.7 k) rad about axes spread over the
# unit sphere (a Fibonacci lattice: axis k at polar angle acos(1 - (2k + 1)/40), azimuth 2.39996 k).
format: spheres/1
name: calibration-survey
testbed: iss
vehicle: flight
plugins: []
simulation: {seed: 1, duration_limit: 700, gravity: zero, true_testbed: iss_misplaced}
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
          - repeat: {for: k, count: 40}
            maneuvers:
              - name: "survey waypoint ${k + 1}"
                sequence:
                  - regulate_specified:
                      position: ["${1 + 0.45 * sin(0.61 * k + 0.3)}", "${1 + 0.45 * sin(0.83 * k + 1.9)}",
                                 "${1 + 0.45 * sin(1.07 * k + 4.1)}"]
                      quaternion: ["${sin((1.4 + 1.05 * sin(2.7 * k)) / 2) * sqrt(1 - (1 - (2 * k + 1) / 40)^2) * cos(2.39996 * k)}",
                                   "${sin((1.4 + 1.05 * sin(2.7 * k)) / 2) * sqrt(1 - (1 - (2 * k + 1) / 40)^2) * sin(2.39996 * k)}",
                                   "${sin((1.4 + 1.05 * sin(2.7 * k)) / 2) * (1 - (2 * k + 1) / 40)}",
                                   "${cos((1.4 + 1.05 * sin(2.7 * k)) / 2)}"]
                  - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
                  - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
                  - mix_simple: {min_pulse_ms: 15}
                  - terminate_elapsed: {time: 15.0}
