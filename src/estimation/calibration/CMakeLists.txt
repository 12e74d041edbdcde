# spheres_calibration: offline beacon calibration with Ceres (docs/DESIGN.md §8, README.md here). Offline
# code: it may allocate, and it is never linked into sphere_exec (the dependency_rule test checks).
add_library(spheres_calibration
  survey.cpp
  imu_track.cpp
  initial_trajectory.cpp
  residuals.cpp
  calibrate.cpp
  testbed_output.cpp
  report.cpp
  job.cpp)
add_library(spheres::calibration ALIAS spheres_calibration)
target_link_libraries(spheres_calibration PUBLIC spheres_estimation spheres_core nlohmann_json::nlohmann_json
                      PRIVATE Ceres::ceres fmt::fmt spheres_build_flags)
