# sphere_calibrate: offline beacon calibration (docs/DESIGN.md §8). Links the calibration library (Ceres);
# flight code never does.
add_executable(sphere_calibrate main.cpp)
target_link_libraries(sphere_calibrate PRIVATE spheres_calibration spheres_app_cli fmt::fmt spheres_build_flags)
target_compile_definitions(sphere_calibrate PRIVATE SPHERES_PLOT_CALIBRATION="${PROJECT_SOURCE_DIR}/apps/plot_calibration.py")
