# spheres_estimation: PADS (Ch. 3), docs/DESIGN.md §5. Depends on spheres_core (and Eigen) only; it never
# includes a plant header. See README.md here.
add_library(spheres_estimation
  bias_table.cpp
  pads_config.cpp
  measurements.cpp
  propagation.cpp
  qmethod.cpp
  thesis_steps.cpp
  memoryless.cpp
  thesis_filter.cpp
  mekf.cpp
  estimator.cpp)
add_library(spheres::estimation ALIAS spheres_estimation)
target_link_libraries(spheres_estimation PUBLIC spheres_core Eigen3::Eigen PRIVATE spheres_build_flags spheres_speed_flags)
target_compile_definitions(spheres_estimation PRIVATE SPHERES_SOURCE_CONFIG_DIR="${SPHERES_SOURCE_CONFIG_DIR}")

