# spheres_core: the math, model types and located-YAML configuration that every other library
# uses (quaternions of App. A, vehicle model of Tables 2.1/2.3), and the raw session log format
# (rawlog.cpp, RAWLOG.md), and the safe creation of output files (output_file.cpp); a run's
# configuration files parsed once, ahead (documents.cpp).
add_library(spheres_core
  yaml_node.cpp
  documents.cpp
  vehicle_config.cpp
  config_paths.cpp
  testbed_config.cpp
  rawlog.cpp
  output_file.cpp
  run_directory.cpp
  overrides.cpp
  table_keys.cpp)
add_library(spheres::core ALIAS spheres_core)
target_include_directories(spheres_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# nlohmann_json: the raw session logs' JSON header (spheres/record/rawlog.hpp). Threads: the
# configuration files parsed ahead (documents.cpp).
find_package(Threads REQUIRED)
target_link_libraries(spheres_core PUBLIC Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json Threads::Threads PRIVATE spheres_build_flags spheres_speed_flags)
target_compile_definitions(spheres_core PRIVATE SPHERES_SOURCE_CONFIG_DIR="${SPHERES_SOURCE_CONFIG_DIR}")

# The allocation probe (spheres/util/alloc_probe.hpp): an object library, so that its malloc
# replacements are linked whole into the benchmarks and tests that ask for it, and nowhere else.
add_library(spheres_alloc_probe OBJECT alloc_probe.cpp)
target_include_directories(spheres_alloc_probe PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_link_libraries(spheres_alloc_probe PRIVATE spheres_build_flags)
