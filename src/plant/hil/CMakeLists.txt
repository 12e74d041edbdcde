# spheres_hil_wires: the DDS wires of the hardware-in-the-loop substitute (docs/DESIGN.md §2, §7): the
# IDL types (compiled by fastddsgen at build time, nothing generated is committed), their
# conversions to and from the HAL types, the topic names and QoS, and a participant wrapper that
# keeps traffic on this host. Depends on the HAL headers (include/spheres/hal, header-only) and
# Fast DDS only: sphere_exec links it, the plant library does not, and it links no spheres library.
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_program(FASTDDSGEN_EXECUTABLE fastddsgen REQUIRED)

set(_idl ${CMAKE_CURRENT_SOURCE_DIR}/spheres_hil.idl)
# Generated into <build>/.../generated/spheres/hil/ so that users include "spheres/hil/spheres_hil.h".
set(_gen_root ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(_gen_dir ${_gen_root}/spheres/hil)
set(_gen_sources ${_gen_dir}/spheres_hil.cxx ${_gen_dir}/spheres_hilPubSubTypes.cxx)
set(_gen_headers ${_gen_dir}/spheres_hil.h ${_gen_dir}/spheres_hilPubSubTypes.h)
add_custom_command(
  OUTPUT ${_gen_sources} ${_gen_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen_dir}
  COMMAND ${FASTDDSGEN_EXECUTABLE} -replace -cs -d ${_gen_dir} ${_idl}
  DEPENDS ${_idl}
  COMMENT "fastddsgen: generating the HIL wire types from spheres_hil.idl"
  VERBATIM)

add_library(spheres_hil_wires
  convert.cpp
  participant.cpp
  security.cpp
  type_support.cpp
  ${_gen_sources})
add_library(spheres::hil_wires ALIAS spheres_hil_wires)
# The generated headers are SYSTEM: they reach our own code and the tests without its warnings.
target_include_directories(spheres_hil_wires
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_include_directories(spheres_hil_wires SYSTEM PUBLIC $<BUILD_INTERFACE:${_gen_root}>)
target_link_libraries(spheres_hil_wires PUBLIC fastrtps fastcdr PRIVATE spheres_build_flags)
# Generated code is not ours: no -Werror on it (it compiles clean today, MACHINE.md; a future
# fastddsgen must not break the build).
set_source_files_properties(${_gen_sources} PROPERTIES GENERATED TRUE COMPILE_OPTIONS "-w")
