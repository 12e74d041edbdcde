// The messages spheres and the ground exchange over STS/STL (Section 4.2.4, B.3.4, B.3.6), and
// their byte layout in a hal::RadioPacket payload:
//   [0] type  [1..4] sender's testbed time (spheresTime, ms, int32 LE)  [5..] type-specific body
// Every received packet is checked for its type and exact length; a malformed or truncated one is
// counted and dropped, never trusted.
#pragma once

#include <cstdint>
#include <optional>

#include "spheres/hal/types.hpp"
#include "spheres/model/state.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/types.hpp"

namespace spheres::exec {

enum class MsgType : std::uint8_t {
  // sphere ↔ sphere (STS): flow control and state sharing, the SCI's messages (B.3.4) in the
  // order of sci::SciMessage::Type, one up (see to_sci)
  Ready = 1,             ///< signal_ready
  TerminateCommand = 2,  ///< send_terminate: terminate at end_time, go to maneuver
  ForceTerminate = 3,    ///< force_terminate: forced maneuver at time (or on own termination)
  ForceNext = 4,         ///< force_next
  State = 5,             ///< telemetry(DATA_POS …): sender's estimated state
  NextIrTime = 6,        ///< PADS master: tstampNextIR (B.2.3)
  // sphere → ground (STL)
  TestDone = 16,         ///< DATA_TEST_DONE
  // ground → sphere (STL): a control-panel command (5.2.5); the body is the command
  // (sci::GroundCommandType, the one list of them) and its test number
  Ground = 32,
};

constexpr std::int32_t kWaitForTermination = -1;  ///< ForceTerminate.time: "when I terminate" (B.3.6)
constexpr int kNextManeuver = 0;                 ///< maneuver field: the next one in order

struct Message {
  MsgType type = MsgType::Ready;
  std::int32_t stamp_ms = 0;   ///< sender's testbed time
  std::int32_t time_ms = 0;    ///< TerminateCommand end time, ForceTerminate time, NextIrTime
  std::uint8_t maneuver = 0;   ///< maneuver number or kNextManeuver
  std::uint8_t test = 0;       ///< Ground BeginTest: the test (1..200); 0 otherwise
  sci::GroundCommandType command = sci::GroundCommandType::PowerOn;  ///< Ground
  State state;                 ///< State
};

/// A control-panel command as the ground station sends it.
Message ground_message(sci::GroundCommandType command, int test, std::int32_t stamp_ms);

/// True for the sphere-to-sphere messages the SCI exchanges (Ready … State).
bool is_sci(MsgType t);
/// A received SCI message as the SCI sees it (sci::receive): the action time travels as one
/// absolute test time in ms, and every header carries the sender's spheresTime.
sci::SciMessage to_sci(const Message& m);
/// An SCI message of this sphere's outbox on the radio, stamped with its spheresTime [ms].
Message from_sci(const sci::SciMessage& s, std::int32_t stamp_ms);

/// Fills the payload and length of `packet` (channel, destination and sender are the caller's).
void encode(const Message& m, hal::RadioPacket& packet);
/// The message in a packet, or nothing when it is malformed (unknown type, wrong length,
/// non-finite state, test or maneuver number out of 0..200, unknown ground command).
std::optional<Message> decode(const hal::RadioPacket& packet);

}  // namespace spheres::exec
