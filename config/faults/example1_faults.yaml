# A fault campaign for example 1 (sphere_sim campaign config/tests/example1_waypoints.yaml
# --faults config/faults/example1_faults.yaml --runs 10). Each entry is added to its sphere's
# `faults:` list; one without `fault` is the nominal baseline. Times are plant seconds (the test
# begins at 5 s).
format: spheres-faults/1
faults:
  - name: nominal
  - name: thruster 3 stuck open
    sphere: 1
    fault: {type: stuck_open, thruster: 3, at: 20.0}
  - name: thruster 9 stuck closed
    sphere: 1
    fault: {type: stuck_closed, thruster: 9, at: 10.0}
  - name: thruster 1 at half thrust
    sphere: 1
    fault: {type: weak, thruster: 1, factor: 0.5, at: 10.0}
  - name: beacon 2 dead
    sphere: 1
    fault: {type: beacon_dead, beacon: 2, at: 10.0}
  - name: receiver face +x dead
    sphere: 1
    fault: {type: face_dead, face: +x, at: 10.0}
  - name: accelerometer x bias step
    sphere: 1
    fault: {type: accel_bias_step, axis: x, step: 0.005, at: 15.0}
  - name: gyro z bias step
    sphere: 1
    fault: {type: gyro_bias_step, axis: z, step: 0.02, at: 15.0}
  - name: radio lost 10 s
    sphere: 1
    fault: {type: radio_loss, at: 12.0, until: 22.0}
  - name: gyro z range 0.05 rad/s
    sphere: 1
    fault: {type: gyro_saturation, axis: z, range: 0.05, at: 10.0}
  - name: sensor clock jumps 2 s
    sphere: 1
    fault: {type: clock_jump, step: 2.0, at: 20.0}
