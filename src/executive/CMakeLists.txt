# spheres_executive: vehicles, the four tasks, schedulers, housekeeping, radio protocol, telemetry
# (docs/DESIGN.md §3). Uses gnc and estimation; reaches hardware only through include/spheres/hal/.
file(GLOB SPHERES_EXECUTIVE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(spheres_executive ${SPHERES_EXECUTIVE_SOURCES})
add_library(spheres::executive ALIAS spheres_executive)
find_package(Threads REQUIRED)
target_link_libraries(spheres_executive PUBLIC spheres_gnc spheres_estimation Threads::Threads
                      PRIVATE spheres_build_flags spheres_speed_flags)
