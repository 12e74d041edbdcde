# Install rules and the CMake package config: the SCI module authoring kit.
#   cmake --install build --prefix P
# puts headers in P/include/spheres, the libraries in P/lib, the apps in P/bin, the shipped
# configuration in P/share/spheres/config (where installed apps look, src/core/config_paths.cpp),
# the example plugin in P/lib/spheres/plugins, the plugin template and guide in P/share/spheres,
# and a package config so that an out-of-tree plugin does
#   find_package(spheres REQUIRED)   # CMAKE_PREFIX_PATH=P
#   spheres_add_plugin(my_plugin my_module.cpp)   # or target_link_libraries(... spheres::gnc)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(SPHERES_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/spheres)
# SPHERES_INSTALL_PLUGINDIR is set in the top-level CMakeLists.txt: the plugin loader needs it too.

# Libraries (whichever exist; INTERFACE placeholders too). spheres_build_flags and
# spheres_speed_flags are exported because the static libraries name them in their link interface
# ($<LINK_ONLY:...>: only their link part, which is empty, reaches a consumer). Exported as
# spheres::core, spheres::gnc, ...
set(_spheres_export_targets spheres_build_flags spheres_speed_flags)
foreach(_lib spheres_core spheres_gnc spheres_estimation spheres_plant spheres_executive)
  if(TARGET ${_lib})
    list(APPEND _spheres_export_targets ${_lib})
  endif()
endforeach()
foreach(_lib IN LISTS _spheres_export_targets)
  string(REGEX REPLACE "^spheres_" "" _name ${_lib})
  set_target_properties(${_lib} PROPERTIES EXPORT_NAME ${_name})
endforeach()
if(SPHERES_SANITIZE)
  # The installed archives are instrumented: whatever links them needs the sanitizer runtimes.
  target_link_options(spheres_core INTERFACE "$<INSTALL_INTERFACE:-fsanitize=address,undefined>")
endif()
install(TARGETS ${_spheres_export_targets} EXPORT spheresTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/spheres DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT spheresTargets NAMESPACE spheres:: DESTINATION ${SPHERES_INSTALL_CMAKEDIR})

# Apps (whichever exist).
foreach(_app sphere_sim sphere_exec sphere_plant sphere_ctl sphere_hil sphere_calibrate)
  if(TARGET ${_app})
    install(TARGETS ${_app} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()
if(TARGET sphere_hil)  # beside sphere_hil, which runs it for `run --secure` without a set
  install(PROGRAMS ${PROJECT_SOURCE_DIR}/apps/sphere_security/sphere_security DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# Shipped configuration, the example plugin, the plugin template and the module guide.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/spheres/config)
if(TARGET spheres_mix_com)
  install(TARGETS spheres_mix_com LIBRARY DESTINATION ${SPHERES_INSTALL_PLUGINDIR})
endif()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/cmake/plugin_template/ DESTINATION ${CMAKE_INSTALL_DATADIR}/spheres/plugin_template
        PATTERN "kit_test.cmake" EXCLUDE)
install(FILES ${PROJECT_SOURCE_DIR}/src/gnc/MODULES.md DESTINATION ${CMAKE_INSTALL_DATADIR}/spheres)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/apps/plot_calibration.py ${PROJECT_SOURCE_DIR}/apps/plot_jitter.py ${PROJECT_SOURCE_DIR}/apps/read_rawlog.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/spheres)  # sphere_calibrate looks for its plot script here

# Package config.
file(STRINGS ${PROJECT_SOURCE_DIR}/include/spheres/sci/plugin.hpp _abi REGEX "^#define SPHERES_SCI_ABI_VERSION [0-9]+")
string(REGEX REPLACE ".* ([0-9]+)$" "\\1" SPHERES_SCI_ABI_VERSION "${_abi}")
set(SPHERES_CONFIG_HAVE_PLANT OFF)
if(TARGET spheres_plant)
  set(SPHERES_CONFIG_HAVE_PLANT ON)
endif()
set(SPHERES_CONFIG_HAVE_EXECUTIVE OFF)
if(TARGET spheres_executive)
  set(SPHERES_CONFIG_HAVE_EXECUTIVE ON)
endif()
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/spheresConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/spheresConfig.cmake
                              INSTALL_DESTINATION ${SPHERES_INSTALL_CMAKEDIR}
                              PATH_VARS SPHERES_INSTALL_PLUGINDIR CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/spheresConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/spheresConfig.cmake ${PROJECT_BINARY_DIR}/spheresConfigVersion.cmake
        DESTINATION ${SPHERES_INSTALL_CMAKEDIR})
