# sphere_hil: starts and stops the HIL processes (by PID) and reports like sphere_sim run.
add_executable(sphere_hil main.cpp bench_rtt.cpp)
target_link_libraries(sphere_hil PRIVATE spheres_hil_node spheres_simulation fmt::fmt nlohmann_json::nlohmann_json
                      spheres_build_flags)
