# sphere_sim: the simulation front end (inspect, validate, run, campaign, bench: one file per subcommand).
# Each subcommand is one file (see command.hpp); globbed so adding one needs no edit here.
file(GLOB SPHERE_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(sphere_sim ${SPHERE_SIM_SOURCES})
# Not the calibration library: `bench calibration` runs sphere_calibrate (bench_calibration.cpp), so
# sphere_sim does not load Ceres's solver libraries (3 ms of every process's start).
target_link_libraries(sphere_sim PRIVATE spheres_simulation spheres_plant spheres_gnc spheres_core spheres_app_cli fmt::fmt
                      nlohmann_json::nlohmann_json yaml-cpp spheres_build_flags
                      spheres_alloc_probe)  # bench jitter reports the flight threads' allocations after start
target_compile_definitions(sphere_sim PRIVATE SPHERES_PLOT_JITTER="${PROJECT_SOURCE_DIR}/apps/plot_jitter.py"
                           SPHERES_PLOT_CAMPAIGN="${PROJECT_SOURCE_DIR}/apps/plot_campaign.py")
add_dependencies(sphere_sim sphere_calibrate)  # bench calibration runs it from the build tree
