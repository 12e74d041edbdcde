# sphere_exec: one vehicle's flight software over DDS. Links the executive and the HIL node
# library, never the plant (the dependency_rule CTest checks this target).
add_executable(sphere_exec main.cpp exec_link.cpp realtime_link.cpp)
target_link_libraries(sphere_exec PRIVATE spheres_hil_node spheres_executive spheres_gnc spheres_core fmt::fmt
                      spheres_build_flags
                      spheres_alloc_probe)  # counts the flight threads' allocations after start (summary.json)
