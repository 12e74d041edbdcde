// Housekeeping (Hilstad 2002, B.3.6 and Fig. 4-5; the operational rules of 4.2.4) as one state
// machine: the states are the control task's phases, the events are what the ground, the
// estimate and the maneuver sequence tell it. housekeeping_next() is the whole transition table;
// the Vehicle runs the entry actions of the state it enters (src/executive/README.md has the
// diagram, which a test holds to this function).
#pragma once

#include <cstdint>
#include <optional>

#include "spheres/executive/telemetry.hpp"

namespace spheres::exec {

/// What may move the control task from one phase (telemetry.hpp's Phase: Off, Idle,
/// StationKeeping, Test, NullingVelocity) to another.
enum class HousekeepingEvent : std::uint8_t {
  PowerOn,           ///< the first control job after power on (a clean ctrl)
  PowerOff,
  Enable,            ///< ground: enable (4.2.4 rule 1: station keeping where the sphere is)
  BeginTest,         ///< ground: begin test N, a test this sphere has
  Abort,             ///< ground: abort (thrusters off, drift, PADS goes on)
  LeftVolume,        ///< the estimate left the test volume (4.2.4 rule 2)
  ThrusterFault,     ///< the fault detector confirmed a failed thruster: as an abort
  SequenceFinished,  ///< the test's last maneuver terminated (or a forced one past the last)
  VelocityNulled,    ///< the post-test nulling terminated (velocity held, or its timeout)
};

const char* housekeeping_event_name(HousekeepingEvent e);  ///< "power_on", "enable", …

/// The phase `from` goes to on `e`, or nothing when the event does not apply there. A value
/// equal to `from` is a transition too (its entry actions run again): enable while station
/// keeping restarts station keeping where the sphere is now, begin test while testing restarts
/// the test at its first maneuver.
std::optional<Phase> housekeeping_next(Phase from, HousekeepingEvent e);

/// True in the phases where the control task runs maneuvers (and may fire thrusters).
constexpr bool controlling(Phase p) {
  return p == Phase::StationKeeping || p == Phase::Test || p == Phase::NullingVelocity;
}

}  // namespace spheres::exec
