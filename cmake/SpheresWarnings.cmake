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
