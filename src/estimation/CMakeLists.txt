# spheres_estimation: PADS (Ch. 3), DESIGN.md §5. Depends on spheres_core only.
# Nothing is implemented yet (the PADS issue fills it); an interface library keeps the layout.
add_library(spheres_estimation INTERFACE)
add_library(spheres::estimation ALIAS spheres_estimation)
target_link_libraries(spheres_estimation INTERFACE spheres_core)
