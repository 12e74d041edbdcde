# Warnings and sanitizers applied to every target of the project (not to third-party code).
add_library(spheres_build_flags INTERFACE)
target_compile_options(spheres_build_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion)
if(SPHERES_WERROR)
  target_compile_options(spheres_build_flags INTERFACE -Werror)
endif()

# The libraries on the flight path (core, gnc, estimation, plant, executive, and sphere_sim's
# simulation): -O3 and no errno from the math functions (nothing reads it; a sqrt needs no call
# then). Measured (callgrind, the flight's instructions): example 3 -12 %, example 2 -12 %, the
# three-sphere hold -11 %, the one-sphere hold -8 %; the same telemetry bytes (neither flag
# reorders floating-point arithmetic); the five libraries compile 3 % longer. Not in the sanitizer
# and fuzz builds, which check memory, not speed. (-O3 with link-time optimisation gave ~15 % more
# but more than doubled the libraries' compile.)
add_library(spheres_speed_flags INTERFACE)
if(NOT SPHERES_SANITIZE AND NOT SPHERES_FUZZ AND CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo)$")
  target_compile_options(spheres_speed_flags INTERFACE -O3 -fno-math-errno)
endif()

if(SPHERES_SANITIZE)
  # Global on purpose: every object file and every link (tests, apps, plugins) must carry the runtime.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(SPHERES_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SPHERES_FUZZ needs clang (libFuzzer): configure with CXX=clang++ (cmake/spheres.sh fuzz)")
  endif()
  if(SPHERES_SANITIZE)
    message(FATAL_ERROR "SPHERES_FUZZ already builds with ASan + UBSan; leave SPHERES_SANITIZE off")
  endif()
  # Global for the same reason: every library a fuzz target links carries the coverage
  # instrumentation (fuzzer-no-link) and the sanitizers; only the fuzz targets themselves link
  # libFuzzer's main (-fsanitize=fuzzer, tests/fuzz/CMakeLists.txt). UBSan must not recover: a
  # report has to stop the run so that libFuzzer keeps the input. _GLIBCXX_ASSERTIONS: libstdc++'s
  # bounds checks (operator[] of vector, string, array) report what ASan cannot see inside an object.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
                      -D_GLIBCXX_ASSERTIONS)
  add_link_options(-fsanitize=address,undefined)
endif()
