# Open-loop pulses of 10–300 ms on the pure +x force pair (thrusters 1 and 2, Table 2.3: their
# torques cancel), each in a maneuver of its own followed by a rest, so the plant's truth shows the
# impulse of every pulse (no pulse may be 1 ms short). Flown by both schedulers.
format: spheres/1
name: exec-pulses
testbed: iss
vehicle: flight
pads: {global_rate: 0}
simulation: {seed: 3, duration_limit: 20, gravity: zero}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 0.3, cmd: enable}
  - {at: 1.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    pads_master: true
    true_initial_state: {position: [0.5, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
    init: {position: [0.5, 1.0, 1.0], control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - repeat: {for: u, values: [0.010, 0.015, 0.020, 0.050, 0.100, 0.300]}
            maneuvers:
              - name: "pulse ${u} s"
                sequence:
                  - thrusters_timed: {thrusters: [1, 2], on_time: "${u}"}
                  - terminate_elapsed: {time: 0.6}
