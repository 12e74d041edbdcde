# sphere_security: the script that makes a DDS Security set for the HIL. Copied
# into the build tree beside the other programs, where sphere_hil finds it (children.hpp).
configure_file(sphere_security ${CMAKE_CURRENT_BINARY_DIR}/sphere_security COPYONLY)
