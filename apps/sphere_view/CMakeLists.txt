# sphere_view: the browser view of a run (a Python server and a three.js page, Debian's python3
# and libjs-three). Copied into the build tree, where `sphere_sim run --view` finds it
# (build/apps/sphere_view/sphere_view); the page's files stay beside the script.
foreach(f sphere_view view.html view.js)
  configure_file(${f} ${CMAKE_CURRENT_BINARY_DIR}/${f} COPYONLY)
endforeach()
