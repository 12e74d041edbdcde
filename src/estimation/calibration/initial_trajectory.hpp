// The smoother's starting trajectory: the flight software's own estimator (PADS, the MEKF of
// Section 3.5.1) replayed offline over the logged IMU samples and times of flight, with the
// nominal layout — what the sphere believed while it flew the survey.
#pragma once

#include <vector>

#include "spheres/calibration/survey.hpp"
#include "spheres/estimation/bias_table.hpp"
#include "spheres/model/state.hpp"

namespace spheres::calibration {

struct FlashState {
  bool acquired = false;  ///< the estimator had a fix by this flash
  State state;            ///< at the flash
};

/// One entry per flash of `sphere`.
std::vector<FlashState> initial_trajectory(const SphereLog& sphere, const Testbed& nominal,
                                           const estimation::BiasTable& bias_table);

}  // namespace spheres::calibration
