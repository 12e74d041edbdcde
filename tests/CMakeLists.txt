find_package(Catch2 2.13 REQUIRED)
include(Catch)

add_library(spheres_test_main STATIC main.cpp)
target_link_libraries(spheres_test_main PUBLIC Catch2::Catch2)

# One executable per src/ library keeps link times short and failures easy to place.
function(spheres_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE spheres_test_main ${T_LIBS} spheres_build_flags)
  target_compile_definitions(${name} PRIVATE
    SPHERES_SOURCE_CONFIG_DIR="${SPHERES_SOURCE_CONFIG_DIR}"
    SPHERES_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES TIMEOUT 300)
endfunction()

spheres_test(test_core
  SOURCES core/test_quaternion.cpp core/test_yaml_node.cpp core/test_vehicle_config.cpp
  LIBS spheres_core)
spheres_test(test_gnc
  SOURCES gnc/test_thruster_mixing.cpp gnc/test_pulse_modulation.cpp
  LIBS spheres_gnc)
spheres_test(test_apps
  SOURCES apps/test_sphere_sim_inspect.cpp
  LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(test_apps PRIVATE SPHERE_SIM_EXE="$<TARGET_FILE:sphere_sim>")
add_dependencies(test_apps sphere_sim)
spheres_test(test_plant
  SOURCES plant/test_radio.cpp plant/test_world.cpp plant/test_thrusters.cpp plant/test_imu.cpp
          plant/test_ultrasound.cpp plant/test_determinism.cpp plant/test_scenario.cpp
  LIBS spheres_plant)
