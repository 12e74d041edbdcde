find_package(Catch2 2.13 REQUIRED)
include(Catch)

add_library(spheres_test_main STATIC main.cpp)
target_link_libraries(spheres_test_main PUBLIC Catch2::Catch2)

# One executable per src/ library keeps link times short and failures easy to place.
function(spheres_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE spheres_test_main ${T_LIBS} spheres_build_flags)
  target_compile_definitions(${name} PRIVATE
    SPHERES_SOURCE_CONFIG_DIR="${SPHERES_SOURCE_CONFIG_DIR}"
    SPHERES_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES TIMEOUT 300)
endfunction()

# Each folder's *.cpp form one executable (globbed: adding a test file needs no edit here).
function(spheres_test_folder name folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(sources)
    spheres_test(${name} SOURCES ${sources} LIBS ${ARGN})
  endif()
endfunction()

spheres_test_folder(test_core core spheres_core)
spheres_test_folder(test_gnc gnc spheres_gnc)
spheres_test_folder(test_plant plant spheres_plant)
spheres_test_folder(test_estimation estimation spheres_estimation spheres_plant)
spheres_test_folder(test_sci sci spheres_gnc)
spheres_test_folder(test_executive executive spheres_executive spheres_plant)
spheres_test_folder(test_apps apps nlohmann_json::nlohmann_json)
if(TARGET test_apps)
  target_compile_definitions(test_apps PRIVATE SPHERE_SIM_EXE="$<TARGET_FILE:sphere_sim>")
  add_dependencies(test_apps sphere_sim)
endif()
