// sphere_ctl's control panel (Section 5.2, 5.2.5): the laptop's ground station in a real-time HIL
// session, typed at by a person. Commands (stdin, one per line):
//   on [N]  enable [N]  begin T [N]  abort [N]  off [N]  status  quit
// (N: a sphere 1-3; without it every sphere of the session). Each goes out at once as an STL
// packet through the plant's radio model, as the reference's laptop did. A live status line per
// sphere (alive, phase, test, maneuver, position error, propellant, battery) is printed every
// second and on `status`, from the spheres' status topics and heartbeats.
#pragma once

#include <atomic>
#include <iosfwd>
#include <string>

#include "spheres/hil/participant.hpp"

namespace spheres::hilnode {

/// Runs the panel until `quit`, the end of the run or `stop` (at the end of its input it keeps
/// showing the status lines until the run ends); returns the exit code
/// (0, or 1 when the plant vanished).
int run_panel(hil::Participant& participant, std::istream& in, const std::atomic<bool>& stop, double wait_peers_s);

}  // namespace spheres::hilnode
