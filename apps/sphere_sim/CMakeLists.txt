# sphere_sim: the simulation front end (inspect now; validate, run and bench come with later issues).
add_executable(sphere_sim
  main.cpp
  inspect_vehicle.cpp
  bench_plant.cpp)
target_link_libraries(sphere_sim PRIVATE spheres_plant spheres_gnc spheres_core CLI11::CLI11 fmt::fmt
                      nlohmann_json::nlohmann_json spheres_build_flags)
