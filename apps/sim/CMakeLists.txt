# spheres_simulation: the harness that connects flight software (executive) and plant through
# hal::Hardware — used by sphere_sim run and by the scenario tests.
add_library(spheres_simulation simulation.cpp table_check.cpp vehicle_report.cpp)
target_include_directories(spheres_simulation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(spheres_simulation PUBLIC spheres_executive spheres_plant nlohmann_json::nlohmann_json
                      PRIVATE spheres_build_flags spheres_speed_flags)
