#include "spheres/executive/housekeeping.hpp"

namespace spheres::exec {

const char* housekeeping_event_name(HousekeepingEvent e) {
  switch (e) {
    case HousekeepingEvent::PowerOn: return "power_on";
    case HousekeepingEvent::PowerOff: return "power_off";
    case HousekeepingEvent::Enable: return "enable";
    case HousekeepingEvent::BeginTest: return "begin_test";
    case HousekeepingEvent::Abort: return "abort";
    case HousekeepingEvent::LeftVolume: return "left_volume";
    case HousekeepingEvent::ThrusterFault: return "thruster_fault";
    case HousekeepingEvent::SequenceFinished: return "sequence_finished";
    case HousekeepingEvent::VelocityNulled: return "velocity_nulled";
  }
  return "?";
}

std::optional<Phase> housekeeping_next(Phase from, HousekeepingEvent e) {
  using E = HousekeepingEvent;
  if (e == E::PowerOff) return from == Phase::Off ? std::nullopt : std::optional<Phase>(Phase::Off);
  if (from == Phase::Off) return e == E::PowerOn ? std::optional<Phase>(Phase::Idle) : std::nullopt;
  switch (e) {
    case E::PowerOn:
    case E::PowerOff: return std::nullopt;  // already on
    case E::Enable:
      // Rule 1 applies out of control and restarts station keeping; a test or its nulling goes on.
      if (from == Phase::Idle || from == Phase::StationKeeping) return Phase::StationKeeping;
      return std::nullopt;
    case E::BeginTest: return Phase::Test;  // from idle too: begin test turns control on
    case E::Abort:
    case E::LeftVolume:
    case E::ThrusterFault: return controlling(from) ? std::optional<Phase>(Phase::Idle) : std::nullopt;
    case E::SequenceFinished: return from == Phase::Test ? std::optional<Phase>(Phase::NullingVelocity) : std::nullopt;
    case E::VelocityNulled: return from == Phase::NullingVelocity ? std::optional<Phase>(Phase::Idle) : std::nullopt;
  }
  return std::nullopt;
}

}  // namespace spheres::exec
