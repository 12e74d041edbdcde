# spheres_plant: the simulated hardware behind include/spheres/hal/ (DESIGN.md §6).
# Nothing is implemented yet (the plant issue fills it); an interface library keeps the layout.
add_library(spheres_plant INTERFACE)
add_library(spheres::plant ALIAS spheres_plant)
target_link_libraries(spheres_plant INTERFACE spheres_core)
