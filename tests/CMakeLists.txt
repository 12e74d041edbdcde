find_package(Catch2 2.13 REQUIRED)
include(Catch)

add_library(spheres_test_main STATIC main.cpp)
target_link_libraries(spheres_test_main PUBLIC Catch2::Catch2)

# One executable per src/ library keeps link times short and failures easy to place.
function(spheres_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  # spheres_alloc_probe: the one allocation hook (tests/support/alloc_guard.hpp).
  target_link_libraries(${name} PRIVATE spheres_test_main ${T_LIBS} spheres_build_flags spheres_alloc_probe)
  target_compile_definitions(${name} PRIVATE
    SPHERES_SOURCE_CONFIG_DIR="${SPHERES_SOURCE_CONFIG_DIR}"
    SPHERES_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  if(name STREQUAL "test_stress")
    # Timing gates under load (cmake/spheres.sh stress): serial, never beside other tests.
    catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES TIMEOUT 3600 RUN_SERIAL TRUE LABELS stress)
  elseif(name STREQUAL "test_soak")
    # Hours of simulated flight (cmake/spheres.sh soak): serial, not in the quick suite.
    catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES TIMEOUT 7200 RUN_SERIAL TRUE LABELS soak)
  elseif(name STREQUAL "test_hil_process")
    catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE LABELS hil)
  else()
    catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES TIMEOUT 300)
  endif()
endfunction()

# Each folder's *.cpp form one executable (globbed: adding a test file needs no edit here).
function(spheres_test_folder name folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(sources)
    spheres_test(${name} SOURCES ${sources} LIBS ${ARGN})
  endif()
endfunction()

spheres_test_folder(test_core core spheres_core)
spheres_test_folder(test_gnc gnc spheres_gnc)
spheres_test_folder(test_plant plant spheres_plant)
spheres_test_folder(test_estimation estimation spheres_estimation spheres_plant)
spheres_test_folder(test_sci sci spheres_gnc)
spheres_test_folder(test_hil hil spheres_hil_wires)
if(TARGET test_hil)  # the DDS Security set maker (tests/hil/test_security.cpp)
  target_compile_definitions(test_hil PRIVATE SPHERE_SECURITY_SCRIPT="${PROJECT_SOURCE_DIR}/apps/sphere_security/sphere_security")
endif()
spheres_test_folder(test_executive executive spheres_executive spheres_plant spheres_simulation)
spheres_test_folder(test_apps apps nlohmann_json::nlohmann_json spheres_core)  # core: the raw log reader
# The HIL processes (sphere_hil, sphere_plant, sphere_exec, sphere_ctl) against sphere_sim. Serial:
# the tests count processes and /dev/shm files, and time-share two cores with four processes.
spheres_test_folder(test_hil_process hil_process spheres_hil_node nlohmann_json::nlohmann_json)
if(TARGET test_hil_process)
  target_compile_definitions(test_hil_process PRIVATE SPHERE_SIM_EXE="$<TARGET_FILE:sphere_sim>"
                             SPHERE_HIL_EXE="$<TARGET_FILE:sphere_hil>"
                             SPHERE_PLANT_EXE="$<TARGET_FILE:sphere_plant>"
                             SPHERE_EXEC_EXE="$<TARGET_FILE:sphere_exec>"
                             SPHERE_CTL_EXE="$<TARGET_FILE:sphere_ctl>"
                             SPHERE_SECURITY_SCRIPT="${PROJECT_SOURCE_DIR}/apps/sphere_security/sphere_security")
  add_dependencies(test_hil_process sphere_sim sphere_hil sphere_plant sphere_exec sphere_ctl)
endif()
spheres_test_folder(test_stress stress nlohmann_json::nlohmann_json)
spheres_test_folder(test_soak soak nlohmann_json::nlohmann_json)
if(TARGET test_soak)
  target_compile_definitions(test_soak PRIVATE SPHERE_SIM_EXE="$<TARGET_FILE:sphere_sim>")
  add_dependencies(test_soak sphere_sim)
endif()
if(TARGET test_stress)
  target_compile_definitions(test_stress PRIVATE SPHERE_SIM_EXE="$<TARGET_FILE:sphere_sim>")
  add_dependencies(test_stress sphere_sim)
endif()
if(TARGET test_apps)
  target_compile_definitions(test_apps PRIVATE SPHERE_SIM_EXE="$<TARGET_FILE:sphere_sim>")
  add_dependencies(test_apps sphere_sim)
  if(TARGET spheres_test_plugin_misbehaving)  # a plugin module that throws or crashes in flight
    set_source_files_properties(apps/test_sphere_sim_plugin_failures.cpp PROPERTIES COMPILE_DEFINITIONS
      "SPHERES_TEST_PLUGIN_MISBEHAVING=\"$<TARGET_FILE:spheres_test_plugin_misbehaving>\"")
    add_dependencies(test_apps spheres_test_plugin_misbehaving)
  endif()
endif()

# --- test_sci settings (the SCI) -----------------------------------------------------------------
# The loader tests dlopen the example plugin and the broken fixture plugins built in
# src/gnc/plugins/; test_sci runs `sphere_sim validate`; the module authoring kit is checked by
# installing into a temporary prefix and building cmake/plugin_template against it out of tree.
if(TARGET test_sci)
  set(_sci_plugins spheres_mix_com spheres_test_plugin_no_entry spheres_test_plugin_abi spheres_test_plugin_failing
                   spheres_test_plugin_throw_int spheres_test_plugin_throw_std spheres_test_plugin_misbehaving
                   spheres_test_plugin_constructor)
  add_dependencies(test_sci ${_sci_plugins} sphere_sim)
  target_link_libraries(test_sci PRIVATE spheres_plant)  # the plant reader: both readers refuse a misspelt key alike
  target_compile_definitions(test_sci PRIVATE
    SPHERES_EXAMPLE_PLUGIN="$<TARGET_FILE:spheres_mix_com>"
    SPHERES_TEST_PLUGIN_NO_ENTRY="$<TARGET_FILE:spheres_test_plugin_no_entry>"
    SPHERES_TEST_PLUGIN_ABI="$<TARGET_FILE:spheres_test_plugin_abi>"
    SPHERES_TEST_PLUGIN_FAILING="$<TARGET_FILE:spheres_test_plugin_failing>"
    SPHERES_TEST_PLUGIN_THROW_INT="$<TARGET_FILE:spheres_test_plugin_throw_int>"
    SPHERES_TEST_PLUGIN_THROW_STD="$<TARGET_FILE:spheres_test_plugin_throw_std>"
    SPHERES_TEST_PLUGIN_MISBEHAVING="$<TARGET_FILE:spheres_test_plugin_misbehaving>"
    SPHERES_TEST_PLUGIN_CONSTRUCTOR="$<TARGET_FILE:spheres_test_plugin_constructor>"
    SPHERE_SIM_EXE="$<TARGET_FILE:sphere_sim>")
  add_test(NAME sci_authoring_kit
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/sci_kit -DGENERATOR=${CMAKE_GENERATOR}
                   -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                   -P ${PROJECT_SOURCE_DIR}/cmake/plugin_template/kit_test.cmake)
  set_tests_properties(sci_authoring_kit PROPERTIES TIMEOUT 600 LABELS "sci;install")
  # The per-kind contexts reject a forbidden write at compile time (module.hpp static_asserts).
  add_test(NAME sci_context_rejects_forbidden_write
           COMMAND ${CMAKE_CXX_COMPILER} -std=c++17 -fsyntax-only -I${PROJECT_SOURCE_DIR}/include
                   -I${EIGEN3_INCLUDE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/sci/compile_fail/terminator_writes_control.cpp)
  set_tests_properties(sci_context_rejects_forbidden_write PROPERTIES LABELS "sci"
    PASS_REGULAR_EXPRESSION "only controller and multi-type modules write the control array")
endif()

# The plot script on a real run's telemetry (Debian's python3-matplotlib).
add_test(NAME apps:plot_telemetry
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/plot_telemetry_test.sh $<TARGET_FILE:sphere_sim>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(apps:plot_telemetry PROPERTIES TIMEOUT 120)

# Python tools, run in the project virtualenv (.venv: Debian's python3-venv with --system-site-packages
# for pytest and yaml, plus apps/python/requirements.txt; cmake/spheres.sh deps makes it).
if(NOT EXISTS "${SPHERES_PYTHON}")
  message(WARNING "${SPHERES_PYTHON} is missing: run `bash cmake/spheres.sh deps` (the python:* tests need it)")
endif()
add_test(NAME python:run_to_mcap
         COMMAND ${SPHERES_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_run_to_mcap.py)
set_tests_properties(python:run_to_mcap PROPERTIES TIMEOUT 300 LABELS python
  ENVIRONMENT "SPHERE_SIM=$<TARGET_FILE:sphere_sim>;SPHERES_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
add_test(NAME python:config_schema
         COMMAND ${SPHERES_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_config_schema.py)
set_tests_properties(python:config_schema PROPERTIES TIMEOUT 60 LABELS python ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
# The browser view (apps/sphere_view) in headless Chromium: replay, live (paced lockstep, real time,
# a HIL session, sphere_ctl's panel); screenshots in
# build/tests/view_screenshots/. Not in the sanitizer builds (a paced run is timing, not memory).
if(NOT SPHERES_SANITIZE AND NOT SPHERES_FUZZ)
  add_test(NAME python:view
           COMMAND ${SPHERES_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_view.py)
  set_tests_properties(python:view PROPERTIES TIMEOUT 400 LABELS "python;hil" RUN_SERIAL TRUE
    ENVIRONMENT "SPHERE_SIM=$<TARGET_FILE:sphere_sim>;SPHERE_HIL=$<TARGET_FILE:sphere_hil>;SPHERE_CTL=$<TARGET_FILE:sphere_ctl>;SPHERE_VIEW=${CMAKE_BINARY_DIR}/apps/sphere_view/sphere_view;SPHERES_TEST_OUTPUT=${CMAKE_CURRENT_BINARY_DIR}/view_screenshots;PYTHONDONTWRITEBYTECODE=1")
endif()
# A Cyclone DDS ground station (apps/python/ground.py) in a real-time HIL session over UDP on 127.0.0.1
# (sphere_hil finds sphere_plant and sphere_exec beside itself).
add_test(NAME python:cyclone_ground
         COMMAND ${SPHERES_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_cyclone_ground.py)
set_tests_properties(python:cyclone_ground PROPERTIES TIMEOUT 120 LABELS "python;hil" RUN_SERIAL TRUE
  ENVIRONMENT "SPHERE_HIL=$<TARGET_FILE:sphere_hil>;PYTHONDONTWRITEBYTECODE=1")
# The spheres Python module and its Dask campaigns (apps/python; not built with the sanitizers).
if(TARGET spheres_python)
  foreach(t module campaign gain_sweep)
    add_test(NAME python:${t}
             COMMAND ${SPHERES_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_${t}.py)
    set_tests_properties(python:${t} PROPERTIES TIMEOUT 300 LABELS python
      ENVIRONMENT "SPHERE_SIM=$<TARGET_FILE:sphere_sim>;SPHERES_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONPATH=${SPHERES_PYTHONPATH};PYTHONDONTWRITEBYTECODE=1")
  endforeach()
  set_tests_properties(python:campaign python:gain_sweep PROPERTIES RUN_SERIAL TRUE)  # a worker on every core
endif()

# SIGINT stops a real-time run cleanly (files flushed and closed, exit 1).
add_test(NAME apps:run_sigint
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/run_sigint_test.sh $<TARGET_FILE:sphere_sim> ${PROJECT_SOURCE_DIR})
set_tests_properties(apps:run_sigint PROPERTIES TIMEOUT 60)

# A running run's output folder is locked, and deleting it under the run is an error.
add_test(NAME apps:run_folder
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/run_folder_test.sh $<TARGET_FILE:sphere_sim> ${PROJECT_SOURCE_DIR})
set_tests_properties(apps:run_folder PROPERTIES TIMEOUT 60)

# CTest splits test names at ';': a Catch test named with one would run nothing and pass. Guard it,
# and show the guard catches a bad name.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME test_names_have_no_semicolon
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/support/check_test_names.py
                 ${CMAKE_CURRENT_SOURCE_DIR}/core ${CMAKE_CURRENT_SOURCE_DIR}/gnc ${CMAKE_CURRENT_SOURCE_DIR}/plant
                 ${CMAKE_CURRENT_SOURCE_DIR}/estimation ${CMAKE_CURRENT_SOURCE_DIR}/sci
                 ${CMAKE_CURRENT_SOURCE_DIR}/executive ${CMAKE_CURRENT_SOURCE_DIR}/apps ${CMAKE_CURRENT_SOURCE_DIR}/hil
                 ${CMAKE_CURRENT_SOURCE_DIR}/calibration ${CMAKE_CURRENT_SOURCE_DIR}/hil_process
                 ${CMAKE_CURRENT_SOURCE_DIR}/stress ${CMAKE_CURRENT_SOURCE_DIR}/soak)
add_test(NAME test_names_have_no_semicolon_catches_one
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/support/check_test_names.py
                 ${CMAKE_CURRENT_SOURCE_DIR}/data/test_names)
set_tests_properties(test_names_have_no_semicolon_catches_one PROPERTIES WILL_FAIL TRUE)
add_test(NAME test_names_have_no_leading_dash_catches_one
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/support/check_test_names.py
                 ${CMAKE_CURRENT_SOURCE_DIR}/data/test_names_dash)
set_tests_properties(test_names_have_no_leading_dash_catches_one PROPERTIES WILL_FAIL TRUE)
# Offline beacon calibration: the Ceres smoother, its inputs and outputs, sphere_calibrate.
spheres_test_folder(test_calibration calibration spheres_calibration spheres_simulation spheres_plant Ceres::ceres)
