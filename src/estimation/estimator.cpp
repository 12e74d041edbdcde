#include "spheres/estimation/estimator.hpp"

#include <stdexcept>

#include "spheres/estimation/mekf.hpp"
#include "spheres/estimation/thesis_filter.hpp"

namespace spheres::estimation {

const char* status_name(UpdateStatus s) {
  switch (s) {
    case UpdateStatus::Ok: return "ok";
    case UpdateStatus::Acquired: return "acquired";
    case UpdateStatus::NoMeasurements: return "no_measurements";
    case UpdateStatus::JumpRejected: return "jump_rejected";
    case UpdateStatus::NotAcquired: return "not_acquired";
    case UpdateStatus::Rejected: return "rejected";
  }
  return "?";
}

std::unique_ptr<Estimator> make_estimator(const PadsConfig& config, const VehicleModel& vehicle, const Testbed& testbed,
                                          int sphere_id) {
  if (sphere_id < 1 || sphere_id > hal::kMaxSpheres) throw std::invalid_argument("sphere id must be 1..3");
  if (vehicle.faces.empty()) throw std::invalid_argument("vehicle '" + vehicle.name + "' has no receiver faces");
  if (vehicle.transmitter_face < 0 || vehicle.transmitter_face >= static_cast<int>(vehicle.faces.size()))
    throw std::invalid_argument("vehicle '" + vehicle.name + "' has no valid transmitter face");
  if (config.filter == FilterKind::Mekf) return std::make_unique<Mekf>(config, vehicle, testbed, sphere_id);
  return std::make_unique<ThesisFilter>(config, vehicle, testbed, sphere_id);
}

}  // namespace spheres::estimation
