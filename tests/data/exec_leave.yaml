# Executive scenario: an open-loop push towards the +x wall (thrusters 1 and 2, +x, for 6 s) takes
# the sphere out of the test volume (its centre comes within a shell radius of the wall) while the
# valves are open: the thrusters must be disabled at once. (A target that close to the wall is
# refused before flight: the plan checks.)
# The rule acts on the estimate, and trips when the estimated shell is 1 mm through the wall; the
# true sphere stops at the wall, so an estimate that tracks it to a millimetre may never trip it
# (one seed in three did with the nominal sensors). An accelerometer bias step on x (0.01 m/s²,
# from the push's start) makes the estimate run ahead of the truth by about 10 mm at the wall, on
# every seed tried, as a real estimator error would.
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
    faults:
      - {type: accel_bias_step, axis: x, step: 0.01, at: 2.0}
    tests:
      - test: 1
        maneuvers:
          - name: into the wall
            sequence:
              - thrusters_timed: {thrusters: [1, 2], on_time: 6.0}
              - terminate_elapsed: {time: 30.0}
