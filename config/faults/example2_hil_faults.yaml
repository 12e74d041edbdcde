# A fault campaign over the HIL for example 2 (sphere_sim campaign config/tests/example2_formation.yaml
# --faults config/faults/example2_hil_faults.yaml --runs 3 --hil): each run is sphere_hil run
# --realtime (sphere_plant and one sphere_exec per sphere over DDS), so it takes the table's flight
# time in wall time. exec_restart kills the sphere's sphere_exec with SIGKILL `at` seconds after the
# processes start and starts it again `down` seconds later; the others are plant faults as in
# example1_faults.yaml.
format: spheres-faults/1
faults:
  - name: nominal
  - name: follower executive restarted
    sphere: 2
    fault: {type: exec_restart, at: 20.0, down: 0.5}
  - name: leader thruster 3 stuck open
    sphere: 1
    fault: {type: stuck_open, thruster: 3, at: 30.0}
