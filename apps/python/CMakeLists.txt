# The spheres Python module (apps/python/spheres: the API; spheres_core.cpp: its C++ side, built
# with Debian's pybind11 against Debian's python3). The package is assembled in
# <build>/python/spheres, so `PYTHONPATH=<build>/python` imports it. Not in the sanitizer builds:
# ASan's runtime must come first in a process, and python3 does not bring it.
if(SPHERES_SANITIZE OR SPHERES_FUZZ)
  return()
endif()
if(NOT EXISTS "${SPHERES_PYTHON}")
  message(WARNING "${SPHERES_PYTHON} is missing (bash cmake/spheres.sh deps makes it): the Python module is not built")
  return()
endif()
set(PYBIND11_FINDPYTHON ON)
set(Python_EXECUTABLE "${SPHERES_PYTHON}")
find_package(pybind11 2.10 CONFIG REQUIRED)
pybind11_add_module(spheres_python MODULE spheres_core.cpp)
set_target_properties(spheres_python PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/spheres)
target_link_libraries(spheres_python PRIVATE spheres_simulation spheres_build_flags)
file(GLOB SPHERES_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/spheres/*.py)
set(copied)
foreach(f ${SPHERES_PY_SOURCES})
  get_filename_component(name ${f} NAME)
  set(to ${CMAKE_BINARY_DIR}/python/spheres/${name})
  add_custom_command(OUTPUT ${to} DEPENDS ${f} COMMAND ${CMAKE_COMMAND} -E copy ${f} ${to} VERBATIM)
  list(APPEND copied ${to})
endforeach()
add_custom_target(spheres_python_package ALL DEPENDS ${copied})
add_dependencies(spheres_python spheres_python_package)
set(SPHERES_PYTHONPATH "${CMAKE_BINARY_DIR}/python" PARENT_SCOPE)
