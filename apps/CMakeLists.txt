add_subdirectory(sim)
add_subdirectory(sphere_sim)
