# SCI plugins built with the project.
#   mix_com/  — the example plugin: a centre-of-mass-aware, direction-preserving mixer (Section 2.3.3)
#   testing/  — deliberately broken plugins for the loader tests (no entry symbol, ABI mismatch,
#               failing registration, an entry point that throws, modules that throw or crash, a
#               library constructor with a visible effect); built only with the tests.
function(spheres_sci_plugin target)
  add_library(${target} MODULE ${ARGN})
  target_link_libraries(${target} PRIVATE spheres_gnc spheres_build_flags)
  # Only the entry point is exported, so a plugin's copies of library code never interpose.
  set_target_properties(${target} PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  # GCC marks function-local statics of inline code (Eigen has some) STB_GNU_UNIQUE, which makes
  # a library impossible to unload; without them dlclose really unmaps the plugin.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -fno-gnu-unique)
  endif()
endfunction()

spheres_sci_plugin(spheres_mix_com mix_com/mix_com.cpp)

if(SPHERES_BUILD_TESTS)
  spheres_sci_plugin(spheres_test_plugin_no_entry testing/no_entry.cpp)
  spheres_sci_plugin(spheres_test_plugin_abi testing/abi_mismatch.cpp)
  target_compile_definitions(spheres_test_plugin_abi PRIVATE SPHERES_SCI_ABI_VERSION=999)
  spheres_sci_plugin(spheres_test_plugin_failing testing/failing.cpp)
  spheres_sci_plugin(spheres_test_plugin_throw_int testing/throwing_entry.cpp)
  target_compile_definitions(spheres_test_plugin_throw_int PRIVATE SPHERES_TEST_THROW_STD=0)
  spheres_sci_plugin(spheres_test_plugin_throw_std testing/throwing_entry.cpp)
  target_compile_definitions(spheres_test_plugin_throw_std PRIVATE SPHERES_TEST_THROW_STD=1)
  spheres_sci_plugin(spheres_test_plugin_misbehaving testing/misbehaving.cpp)
  spheres_sci_plugin(spheres_test_plugin_constructor testing/constructor_marker.cpp)
endif()
