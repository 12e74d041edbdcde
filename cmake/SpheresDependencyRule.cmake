# The dependency rule of docs/DESIGN.md §2, checked mechanically: flight code (core, gnc, estimation,
# executive, sphere_exec and the HIL node library it uses) never includes a plant header and never links the plant
# library. The link closure is computed here at configure time from the targets' link
# properties; the include scan runs at test time over the source tree (check_flight_deps.cmake).

# Transitive link closure of `target` (CMake targets only) into `out_var`.
function(spheres_link_closure target out_var)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(NOT TARGET ${t} OR t IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(aliased ${t} ALIASED_TARGET)
    if(aliased)
      list(APPEND todo ${aliased})
    endif()
    foreach(prop LINK_LIBRARIES INTERFACE_LINK_LIBRARIES)
      get_target_property(libs ${t} ${prop})
      if(libs)
        foreach(l ${libs})
          string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" l "${l}")
          list(APPEND todo ${l})
        endforeach()
      endif()
    endforeach()
  endwhile()
  set(${out_var} ${seen} PARENT_SCOPE)
endfunction()

# sphere_exec flies over DDS through spheres_hil_node and spheres_hil_wires (HAL types only).
set(SPHERES_FLIGHT_TARGETS spheres_core spheres_gnc spheres_estimation spheres_executive spheres_hil_wires
    spheres_hil_node sphere_exec)
set(SPHERES_FLIGHT_DIRS src/core src/gnc src/estimation src/executive src/plant/hil apps/hil apps/sphere_exec
    include/spheres/hil
    include/spheres/config include/spheres/estimation include/spheres/executive include/spheres/gnc
    include/spheres/hal include/spheres/math include/spheres/model include/spheres/record include/spheres/sci
    include/spheres/util)
set(_links "")
foreach(t ${SPHERES_FLIGHT_TARGETS})
  if(TARGET ${t})
    spheres_link_closure(${t} closure)
    list(FILTER closure EXCLUDE REGEX "^${t}$")
    list(JOIN closure "," closure)
    list(APPEND _links "${t}=${closure}")
  endif()
endforeach()
list(JOIN _links ";" _links)
list(JOIN SPHERES_FLIGHT_DIRS "," _dirs)

if(SPHERES_BUILD_TESTS)
  add_test(NAME dependency_rule
           COMMAND ${CMAKE_COMMAND} "-DLINKS=${_links}" "-DDIRS=${_dirs}" -DROOT=${PROJECT_SOURCE_DIR}
                   -P ${PROJECT_SOURCE_DIR}/cmake/check_flight_deps.cmake)
  # The check can fail: a fixture tree with a flight file that includes a plant header, and a
  # target list that links the plant, must both be caught.
  add_test(NAME dependency_rule_catches_plant_include
           COMMAND ${CMAKE_COMMAND} "-DLINKS=spheres_gnc=spheres_core" "-DDIRS=flight"
                   -DROOT=${PROJECT_SOURCE_DIR}/tests/data/dependency_rule
                   -P ${PROJECT_SOURCE_DIR}/cmake/check_flight_deps.cmake)
  set_tests_properties(dependency_rule_catches_plant_include PROPERTIES WILL_FAIL TRUE)
  add_test(NAME dependency_rule_catches_plant_link
           COMMAND ${CMAKE_COMMAND} "-DLINKS=spheres_executive=spheres_core,spheres_plant" "-DDIRS=src/core"
                   -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_flight_deps.cmake)
  set_tests_properties(dependency_rule_catches_plant_link PROPERTIES WILL_FAIL TRUE)
  add_test(NAME dependency_rule_catches_calibration_link
           COMMAND ${CMAKE_COMMAND} "-DLINKS=sphere_exec=spheres_core,spheres_calibration" "-DDIRS=src/core"
                   -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_flight_deps.cmake)
  set_tests_properties(dependency_rule_catches_calibration_link PROPERTIES WILL_FAIL TRUE)
endif()
