# spheres_gnc: guidance, navigation-independent control math and the SCI (DESIGN.md §4).
# For now: thruster mixing (Section 2.3) and pulse modulation (Section 2.2).
add_library(spheres_gnc
  thruster_mixing.cpp
  pulse_modulation.cpp)
add_library(spheres::gnc ALIAS spheres_gnc)
target_link_libraries(spheres_gnc PUBLIC spheres_core PRIVATE spheres_build_flags)
