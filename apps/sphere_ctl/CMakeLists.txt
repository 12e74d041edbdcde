# sphere_ctl: the control panel (Section 5.2) on the HIL wires; --script plays a table's ground script.
add_executable(sphere_ctl main.cpp panel.cpp view_feed.cpp)
target_link_libraries(sphere_ctl PRIVATE spheres_hil_node spheres_simulation spheres_executive spheres_gnc spheres_core fmt::fmt
                      spheres_build_flags)
