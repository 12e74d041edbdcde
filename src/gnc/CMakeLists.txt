# spheres_gnc: control math and the Standard Control Interface (docs/DESIGN.md §4):
# thruster mixing (Section 2.3), pulse modulation (Section 2.2), SCI modules, registry, plugin
# loader, maneuver tables and the maneuver runner (Ch. 4.3-4.5, App. B.3).
find_package(PkgConfig REQUIRED)
pkg_check_modules(MUPARSER REQUIRED IMPORTED_TARGET muparser)

add_library(spheres_gnc
  thruster_mixing.cpp
  pulse_modulation.cpp
  thruster_output.cpp
  sci_registry.cpp
  sci_modules_motion.cpp
  sci_modules_flow.cpp
  sci_expression.cpp
  sci_table.cpp
  table_read.cpp
  param_types.cpp
  table_refs.cpp
  table_describe.cpp
  plan_checks.cpp
  sci_runner.cpp
  plugin_boundary.cpp
  plugin_policy.cpp
  plugin_elf.cpp)
add_library(spheres::gnc ALIAS spheres_gnc)
# Where plugins may come from (spheres/sci/plugin_policy.hpp): the install's plugin folder relative
# to its bin folder, and the build tree's plugin folder, trusted only by programs run from the build
# tree. Only plugin_policy.cpp sees these.
include(GNUInstallDirs)
file(RELATIVE_PATH _spheres_plugins_from_bin "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}"
     "${CMAKE_INSTALL_PREFIX}/${SPHERES_INSTALL_PLUGINDIR}")
set_source_files_properties(plugin_policy.cpp PROPERTIES COMPILE_DEFINITIONS
  "SPHERES_PLUGIN_DIR_FROM_BIN=\"${_spheres_plugins_from_bin}\";SPHERES_BUILD_TREE_DIR=\"${CMAKE_BINARY_DIR}\";SPHERES_BUILD_PLUGIN_DIR=\"${CMAKE_CURRENT_BINARY_DIR}/plugins\"")
target_link_libraries(spheres_gnc PUBLIC spheres_core PRIVATE PkgConfig::MUPARSER ${CMAKE_DL_LIBS} spheres_build_flags spheres_speed_flags)
# Plugins link this archive; GCC's STB_GNU_UNIQUE statics (from Eigen's inline code) would make
# every such plugin impossible to unload (see plugins/CMakeLists.txt).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(spheres_gnc PRIVATE -fno-gnu-unique)
endif()

# Plugins: the example shipped with the SCI, and (with the tests) the broken ones the loader tests use.
add_subdirectory(plugins)
