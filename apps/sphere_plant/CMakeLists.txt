# sphere_plant: the plant over DDS (the HIL substitute's physics, time keeper and recorder).
add_executable(sphere_plant main.cpp plant_node.cpp)
target_link_libraries(sphere_plant PRIVATE spheres_hil_node spheres_simulation spheres_plant fmt::fmt spheres_build_flags)
