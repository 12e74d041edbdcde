# Template for an SCI plugin built out of tree against an installed spheres (see README.md here
# and MODULES.md). Configure with the install prefix on CMAKE_PREFIX_PATH:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/spheres/prefix && cmake --build build
# The result, build/libmy_spheres_plugin.so, is what a maneuver table lists under `plugins:`.
cmake_minimum_required(VERSION 3.16)
project(my_spheres_plugin LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(spheres 0.1 REQUIRED)

# spheres_add_plugin: a MODULE library linking spheres::gnc, exporting only the entry point.
spheres_add_plugin(my_spheres_plugin my_module.cpp)
target_compile_options(my_spheres_plugin PRIVATE -Wall -Wextra)
