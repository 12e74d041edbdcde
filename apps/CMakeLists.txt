# The programs' shared command-line checks (header only).
add_library(spheres_app_cli INTERFACE)
target_include_directories(spheres_app_cli INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(spheres_app_cli INTERFACE CLI11::CLI11)

add_subdirectory(sim)
add_subdirectory(sphere_sim)
add_subdirectory(hil)
add_subdirectory(sphere_exec)
add_subdirectory(sphere_plant)
add_subdirectory(sphere_ctl)
add_subdirectory(sphere_hil)
add_subdirectory(sphere_security)
add_subdirectory(sphere_calibrate)
