# spheres_core: the math, model types and located-YAML configuration that every other library
# uses (quaternions of App. A, vehicle model of Tables 2.1/2.3).
add_library(spheres_core
  yaml_node.cpp
  vehicle_config.cpp
  config_paths.cpp
  testbed_config.cpp)
add_library(spheres::core ALIAS spheres_core)
target_include_directories(spheres_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(spheres_core PUBLIC Eigen3::Eigen yaml-cpp PRIVATE spheres_build_flags)
target_compile_definitions(spheres_core PRIVATE SPHERES_SOURCE_CONFIG_DIR="${SPHERES_SOURCE_CONFIG_DIR}")
