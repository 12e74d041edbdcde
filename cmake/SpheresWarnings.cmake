# Warnings and sanitizers applied to every target of the project (not to third-party code).
add_library(spheres_build_flags INTERFACE)
target_compile_options(spheres_build_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion)
if(SPHERES_WERROR)
  target_compile_options(spheres_build_flags INTERFACE -Werror)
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
