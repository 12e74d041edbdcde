# spheres_executive: vehicles, tasks, schedulers, housekeeping (DESIGN.md §3).
# Nothing is implemented yet (the executive issue fills it); an interface library keeps the layout.
add_library(spheres_executive INTERFACE)
add_library(spheres::executive ALIAS spheres_executive)
target_link_libraries(spheres_executive INTERFACE spheres_gnc spheres_estimation)
