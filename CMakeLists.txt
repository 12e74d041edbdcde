cmake_minimum_required(VERSION 3.25)
project(spheres VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Real-time flight executive and test bed for SPHERES-class free flyers")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)   # plugins are shared objects that link our libraries
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(SPHERES_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SPHERES_WERROR "Treat compiler warnings as errors" ON)
option(SPHERES_BUILD_TESTS "Build the Catch2 test suite" ON)
# libFuzzer targets of tests/fuzz (clang only): cmake/spheres.sh fuzz configures build-fuzz/ with it.
option(SPHERES_FUZZ "Build the libFuzzer targets (tests/fuzz) with ASan + UBSan; needs clang" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(cmake/SpheresWarnings.cmake)

# Dependencies: all Debian 12 packages (installed by cmake/spheres.sh), versions in ../shared/MACHINE.md.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(Ceres 2.1 REQUIRED)   # offline calibration only (src/estimation/calibration)

# Where the shipped configuration (vehicles, testbeds, maneuver tables) lives in the source tree;
# installed binaries look next to themselves first (see src/core/config_paths.cpp).
set(SPHERES_SOURCE_CONFIG_DIR "${CMAKE_CURRENT_SOURCE_DIR}/config")

# The install's plugin folder (cmake/SpheresInstall.cmake installs there; the plugin loader finds
# it relative to the running program's bin folder).
include(GNUInstallDirs)
set(SPHERES_INSTALL_PLUGINDIR ${CMAKE_INSTALL_LIBDIR}/spheres/plugins)

# One library per src/ folder; dependencies point one way (docs/DESIGN.md §2):
#   core <- gnc, estimation <- executive ;  core <- plant ;  apps use all.
add_subdirectory(src/core)
add_subdirectory(src/gnc)
add_subdirectory(src/estimation)
add_subdirectory(src/estimation/calibration)
add_subdirectory(src/plant)
add_subdirectory(src/plant/hil)
add_subdirectory(src/executive)
# The project virtualenv (.venv: Debian's python3 with --system-site-packages, plus the pinned
# packages of apps/python/requirements.txt; cmake/spheres.sh deps makes it): the Python module is
# built for it and the python:* tests run in it.
set(SPHERES_PYTHON "${PROJECT_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH "the project virtualenv's python")
add_subdirectory(apps)

if(SPHERES_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPHERES_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
include(cmake/SpheresDependencyRule.cmake)
include(cmake/SpheresInstall.cmake)
