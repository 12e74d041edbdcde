# spheres_plant: the simulated hardware behind include/spheres/hal/ (docs/DESIGN.md §6): ODE world,
# thrusters, IMU, ultrasound beacons, radio, and the in-process Hardware of each sphere.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode>=0.16)
pkg_get_variable(SPHERES_ODE_PRECISION ode precision)
if(NOT SPHERES_ODE_PRECISION STREQUAL "dDOUBLE")
  message(FATAL_ERROR "ODE must be built in double precision (found ${SPHERES_ODE_PRECISION})")
endif()

add_library(spheres_plant
  hardware_model.cpp
  scenario.cpp
  world.cpp
  free_flight.cpp
  thrusters.cpp
  imu_model.cpp
  ultrasound.cpp
  radio.cpp
  plant.cpp)
add_library(spheres::plant ALIAS spheres_plant)
target_link_libraries(spheres_plant PUBLIC spheres_core PRIVATE PkgConfig::ODE spheres_build_flags spheres_speed_flags)
