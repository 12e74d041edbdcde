# libFuzzer targets, configured only with -DSPHERES_FUZZ=ON and clang: the
# libraries they link are then compiled with -fsanitize=fuzzer-no-link,address,undefined
# (cmake/SpheresWarnings.cmake) and each target links libFuzzer's main with -fsanitize=fuzzer.
# cmake/spheres.sh fuzz builds exactly these targets in build-fuzz/ and runs them (README.md here).
#
# A target links the library of the entry point it feeds. Where that library would drag in much
# more than the entry point (the plant: ODE; the executive: the estimators and schedulers), the
# one source file is compiled into the target instead, to keep the fuzz build short.
function(spheres_fuzz_target name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS} spheres_build_flags)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

set(_src ${PROJECT_SOURCE_DIR}/src)
spheres_fuzz_target(fuzz_table LIBS spheres_gnc)
spheres_fuzz_target(fuzz_vehicle SOURCES ${_src}/plant/hardware_model.cpp LIBS spheres_core)
spheres_fuzz_target(fuzz_testbed SOURCES ${_src}/plant/hardware_model.cpp ${_src}/plant/radio.cpp LIBS spheres_core)
# sci_expression.hpp is private to spheres_gnc (muparser comes with the library).
spheres_fuzz_target(fuzz_expression LIBS spheres_gnc)
target_include_directories(fuzz_expression PRIVATE ${_src}/gnc)
spheres_fuzz_target(fuzz_radio SOURCES ${_src}/executive/radio_protocol.cpp LIBS spheres_core)
spheres_fuzz_target(fuzz_dds_samples SOURCES ${_src}/executive/radio_protocol.cpp LIBS spheres_hil_wires spheres_core)
spheres_fuzz_target(fuzz_rawlog LIBS spheres_core)

# `ninja -C build-fuzz fuzz` builds them all (and nothing else).
add_custom_target(fuzz DEPENDS fuzz_table fuzz_vehicle fuzz_testbed fuzz_expression fuzz_radio fuzz_dds_samples
                                fuzz_rawlog)
