# spheres_hil_node: what the HIL processes share (docs/DESIGN.md §7): inboxes and outboxes on the wires,
# the telemetry conversion, the common command-line options. Links the executive and the wires,
# never the plant: sphere_exec uses it (the dependency rule checks).
add_library(spheres_hil_node telemetry_wire.cpp node_options.cpp ground_link.cpp shm_cleanup.cpp children.cpp)
target_include_directories(spheres_hil_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(spheres_hil_node PUBLIC spheres_executive spheres_hil_wires spheres_app_cli PRIVATE fmt::fmt spheres_build_flags)
