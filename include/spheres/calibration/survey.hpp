// A beacon-calibration survey as sphere_calibrate reads it (docs/DESIGN.md §8): the raw session logs of
// one or more spheres (spheres-rawlog/1, src/core/RAWLOG.md) checked against the nominal layout the
// flight software used, cut to the first `max_seconds`, with each flash's wall-beacon receptions.
// Offline code: it allocates freely and is never linked into sphere_exec.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "spheres/hal/types.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/record/rawlog.hpp"

namespace spheres::calibration {

/// One IR flash of one sphere: when the flash was received and the wall-beacon times of flight.
struct Flash {
  hal::Micros t_us = 0;
  std::vector<record::Reception> receptions;  ///< tx 0..4 only (the wall beacons)
};

struct SphereLog {
  int id = 0;
  std::string path;
  std::string vehicle_name;
  VehicleModel vehicle;                ///< from the log's embedded vehicle file
  std::vector<hal::ImuSample> imu;     ///< time order
  std::vector<Flash> flashes;          ///< time order
  std::vector<record::ValveRecord> valves;
};

struct Survey {
  std::string dir;
  Testbed nominal;                     ///< the layout the logs were flown with (checked)
  std::vector<SphereLog> spheres;
  std::optional<double> air_temperature_c;  ///< the session thermometer, when the logs carry it
  std::string bias_table_source;       ///< PADS bias table of the flight software, when given
  std::uint64_t seed = 0;
  double seconds = 0.0;                ///< span of the flashes used
};

struct SurveyOptions {
  double max_seconds = 0.0;            ///< > 0: only the first max_seconds of each log
  std::optional<int> sphere;           ///< only this sphere's log
  std::string vehicle;                 ///< when given, every log must have been flown with this vehicle (name)
};

/// Reads DIR/sphereN.rawlog (sensor logs; truth files are not read). Throws record::RawLogError
/// (file and byte offset) for a missing directory or log, a corrupt or truncated log, a wrong
/// format version, a log of another kind, or a log whose testbed does not match `nominal`
/// (name, beacon ids, positions, slots), whose vehicle is not options.vehicle (when given) or whose
/// embedded vehicle file does not parse.
Survey load_survey(const std::string& dir, const Testbed& nominal, const SurveyOptions& options);

}  // namespace spheres::calibration
