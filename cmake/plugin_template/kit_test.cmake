# CTest driver (tests/CMakeLists.txt, test sci_authoring_kit): the module authoring kit works out of
# tree. Installs the build into a temporary prefix, builds the installed plugin template against it
# with find_package(spheres), and has the installed sphere_sim validate a table that uses the
# plugin's module. Run as: cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -DGENERATOR=...
#                                -DCXX_COMPILER=... -P kit_test.cmake
foreach(v BUILD_DIR SOURCE_DIR WORK_DIR GENERATOR CXX_COMPILER)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "kit_test.cmake: ${v} is not set")
  endif()
endforeach()

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(run_output "${out}${err}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
run("install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
foreach(f include/spheres/sci/plugin.hpp lib/cmake/spheres/spheresConfig.cmake bin/sphere_sim
          share/spheres/config/vehicles/flight.yaml share/spheres/plugin_template/CMakeLists.txt
          share/spheres/MODULES.md)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()

run("configure the template" ${CMAKE_COMMAND} -S ${prefix}/share/spheres/plugin_template -B ${WORK_DIR}/build
    -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix})
run("build the template" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
if(NOT EXISTS ${WORK_DIR}/build/libmy_spheres_plugin.so)
  message(FATAL_ERROR "the template did not produce build/libmy_spheres_plugin.so")
endif()

file(WRITE ${WORK_DIR}/table.yaml [=[
format: spheres/1
name: kit-test
testbed: iss
vehicle: flight
plugins: [build/libmy_spheres_plugin.so]
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 2.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    true_initial_state: {position: [1.0, 1.0, 1.0]}
    tests:
      - test: 1
        maneuvers:
          - name: approach
            sequence:
              - regulate_specified: {position: [1.2, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - bang_off_bang_position: {force_fraction: 0.5}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_pos: {threshold: 0.03, hold_time: 3.0}
]=])
# Plain validate checks the plugin as a file without running it; --load-plugins loads it.
run("validate (plugin not loaded) with the installed sphere_sim" ${prefix}/bin/sphere_sim validate ${WORK_DIR}/table.yaml)
foreach(needle "libmy_spheres_plugin.so" "1 module from plugins not checked: run with --load-plugins")
  string(FIND "${run_output}" "${needle}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "validate output lacks '${needle}':\n${run_output}")
  endif()
endforeach()
run("validate with the installed sphere_sim" ${prefix}/bin/sphere_sim validate --load-plugins ${WORK_DIR}/table.yaml)
foreach(needle "libmy_spheres_plugin.so" "bang_off_bang_position (controller)  force_fraction=0.5  deadband=0.01 m"
               "ok: ${WORK_DIR}/table.yaml is valid")
  string(FIND "${run_output}" "${needle}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "validate output lacks '${needle}':\n${run_output}")
  endif()
endforeach()

# The install's plugin folder is trusted by the installed program (plugin_policy.hpp): a table
# elsewhere may name the example plugin installed there.
file(WRITE ${WORK_DIR}/elsewhere/installed_plugin.yaml "format: spheres/1
name: kit-installed-plugin
testbed: iss
vehicle: flight
plugins: [${prefix}/lib/spheres/plugins/libspheres_mix_com.so]
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 2.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    true_initial_state: {position: [1.0, 1.0, 1.0]}
    tests:
      - test: 1
        maneuvers:
          - name: hold
            sequence:
              - regulate
              - control_position_pd: {gain_pos: 1.0, gain_vel: 3.0}
              - mix_com: {min_pulse_ms: 10}
              - terminate_elapsed: {time: 1.0}
")
run("validate a table naming the installed plugin" ${prefix}/bin/sphere_sim validate --load-plugins
    ${WORK_DIR}/elsewhere/installed_plugin.yaml)
string(FIND "${run_output}" "mix_com (mixer)" at)
if(at EQUAL -1)
  message(FATAL_ERROR "validate output lacks 'mix_com (mixer)':\n${run_output}")
endif()
message(STATUS "authoring kit: installed, template built out of tree, plugin loaded by the installed sphere_sim")
