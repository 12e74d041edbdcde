// Standard Control Interface (SCI) data types: what a module reads and writes during one
// execution of a module sequence (Ch. 4.3, App. B.2), what a sphere knows about the others, and
// the fixed-capacity message outbox that replaces the reference's send_command(...) calls.
//
// Everything here is a plain value type with no heap storage, so the executive can build, copy
// and hand these over on the control task without allocating (docs/DESIGN.md §3).
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "spheres/math/quaternion.hpp"
#include "spheres/model/state.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::sci {

/// The five module types of 4.3.2–4.3.6, the multi-type modules of 4.3.7 and data sharing
/// (the reference's telemetry(...) call, 4.4.2).
enum class ModuleKind { Command, Controller, Mixer, Terminator, FlowControl, MultiType, DataSharing };
constexpr int kModuleKindCount = 7;

const char* kind_name(ModuleKind kind);  ///< "command", "controller", ...

constexpr int kMaxSpheres = 3;            ///< SPHERE1..SPHERE3 (4.3.10 rule 1)
constexpr int kMaxTests = 200;            ///< 4.3.8 rule 3
constexpr int kMaxManeuvers = 200;        ///< 4.3.8 rule 4
constexpr int kMinControlFrequency = 1;   ///< [Hz] B.2.1
constexpr int kMaxControlFrequency = 25;  ///< [Hz] B.2.1, 4.1
constexpr int kDefaultControlFrequency = 10;  ///< [Hz] B.2.1 default

/// next_maneuver values besides a maneuver number 1..N.
constexpr int kNextManeuver = 0;  ///< the reference's NEXT_MANEUVER: increment as usual
constexpr int kTestDone = -1;     ///< the test is complete (the reference's *fTestDone = TRUE)

/// Communications identifier of a sphere: bit k = sphere k (SAT1 = 1 << SPHERE1, 4.4.2).
constexpr std::uint8_t sphere_bit(int id) { return static_cast<std::uint8_t>(1U << id); }

/// find_error(...) of B.3.6: error = target − state for position, velocity and rate; the
/// quaternion part is the normalised error quaternion q_e = q_d * q⁻¹ (Eq. A.26), which the
/// reference writes out component by component.
inline State find_error(const State& target, const State& state) {
  State e;
  e.position = target.position - state.position;
  e.velocity = target.velocity - state.velocity;
  e.rate = target.rate - state.rate;
  e.attitude = attitude_error(target.attitude, state.attitude);
  return e;
}

/// One message between spheres (STS channel). The executive turns outbox messages into radio
/// packets and incoming ones into SphereShared with receive().
struct SciMessage {
  enum Type : std::uint8_t {
    Ready,             ///< signal_ready / wait_for_all (B.3.4): maneuver = the sender's maneuver
    TerminateCommand,  ///< send_terminate: recipient's terminate_commanded acts at test_time + delay
    ForceTerminate,    ///< force_terminate: recipient's housekeeping switches at test_time + delay
    ForceNext,         ///< force_next: recipient switches to `maneuver` when its maneuver ends
    StateShare,        ///< telemetry: the sender's state estimate (the reference's DATA_POS)
  };
  Type type = Ready;
  std::uint8_t to_mask = 0;  ///< bit k = sphere k
  double test_time = 0.0;    ///< sender's test time when sent [s]
  double sent_at = 0.0;      ///< received: the sender's spheresTime when it sent (radio header) [s]
  double delay = 0.0;        ///< [s] TerminateCommand/ForceTerminate: act at test_time + delay
  int maneuver = 0;          ///< commanded maneuver (kNextManeuver = next) or, for Ready, the sender's
  State state;               ///< StateShare: the sender's estimate
};

/// Messages produced in one step. Fixed capacity; a push beyond it is dropped and counted.
class Outbox {
 public:
  static constexpr int kCapacity = 8;
  bool push(const SciMessage& m) {
    if (count_ >= kCapacity) {
      ++dropped_;
      return false;
    }
    messages_[static_cast<std::size_t>(count_++)] = m;
    return true;
  }
  void clear() {
    count_ = 0;
    dropped_ = 0;
  }
  int size() const { return count_; }
  bool empty() const { return count_ == 0; }
  int dropped() const { return dropped_; }
  const SciMessage& operator[](int i) const { return messages_[static_cast<std::size_t>(i)]; }
  const SciMessage* begin() const { return messages_.data(); }
  const SciMessage* end() const { return messages_.data() + count_; }

 private:
  std::array<SciMessage, kCapacity> messages_{};
  int count_ = 0;
  int dropped_ = 0;
};

/// What a sphere knows about the others, filled by the executive from radio messages
/// (the reference's pads.state1..3, ctrl.fReady, ctrl.commandedTime/Maneuver,
/// ctrl.forcedTime/Maneuver; B.2). Index = sphere id 1..3; entry 0 unused.
struct SphereShared {
  std::array<State, 4> peer_state{};     ///< last StateShare from each sphere
  std::array<bool, 4> peer_valid{};      ///< a StateShare has been received
  /// The sender's spheresTime (test-bed clock, B.2.3) when it sent that StateShare [s]: the
  /// state's age is the receiver's spheresTime minus this (test times differ between spheres).
  std::array<double, 4> peer_time{};
  /// Bit k: sphere k signalled ready in the current maneuver — this sphere's own bit included,
  /// set when its own Ready goes out (see after_step). Recomputed from ready_maneuver by
  /// begin_maneuver(), so a Ready that arrives early (the sender already started the maneuver)
  /// is not lost.
  std::uint8_t ready_mask = 0;
  std::array<int, 4> ready_maneuver{};   ///< maneuver each sphere last signalled ready in (0 none)
  struct Commanded {                     ///< from send_terminate; used by terminate_commanded
    bool valid = false;
    double test_time = 0.0;              ///< terminate when this sphere's test time reaches it
    int maneuver = kNextManeuver;
  } commanded;
  struct Forced {                        ///< from force_terminate / force_next; housekeeping (B.3.6)
    bool valid = false;
    int maneuver = kNextManeuver;
    double at_test_time = 0.0;           ///< terminate_now: switch when the test time reaches it
    bool terminate_now = false;          ///< true: force_terminate; false: force_next (at termination)
  } forced;
  std::uint8_t participants = 0;         ///< bit k: sphere k takes part in the test (init_comm, 4.3.10)
};

/// Read-only inputs of one module-sequence execution (the reference's ctrl, pads, sys fields).
struct ControlInputs {
  int sphere_id = 1;            ///< sys.ID
  int test = 0;                 ///< ctrl.testNum
  int maneuver = 0;             ///< ctrl.maneuverNum
  double test_time = 0.0;       ///< ctrl.testTime [s]
  double maneuver_time = 0.0;   ///< ctrl.maneuverTime [s]; exactly 0 on a maneuver's first step
  double control_period = 0.1;  ///< 1 / ctrl.controlFrequency [s]
  const State& estimate;        ///< pads.state
  const SphereShared& shared;
  const VehicleModel& vehicle;
  int pads_master = 0;          ///< sys.fPadsMaster: id of the PADS master; 0 = lowest participant
  double spheres_time = 0.0;    ///< sys.spheresTime: the test-bed clock every sphere shares (B.2.3) [s]
};

/// Everything a module sequence can write. The per-kind contexts (module.hpp) decide which
/// part a module may touch.
struct ControlOutputs {
  State target;                              ///< ctrl.stateTarget (command)
  State error;                               ///< ctrl.stateError (command, via find_error)
  Vec6 control = Vec6::Zero();               ///< ctrl.control: force global, torque body (Table B.2)
  std::array<int, kThrusterCount> on_times_ms{};  ///< prop.thrusters, index = thruster id − 1
  bool terminate = false;                    ///< *fTerminate
  int next_maneuver = kNextManeuver;         ///< ctrl.nextManeuver; kTestDone ends the test
  std::optional<int> control_frequency;      ///< requested ctrl.controlFrequency [Hz], 1..25
  bool consumed_command = false;             ///< the commanded termination was acted on: clear it
  Outbox outbox;
};

/// Executive-side semantics of an incoming message from sphere `from` (B.3.3, B.3.4).
void receive(const SciMessage& m, int from, SphereShared& shared);
/// After a step of sphere `self` in maneuver `maneuver`: its own Ready counts for itself and a
/// consumed commanded termination is cleared ("don't force until commanded again", B.3.3).
void after_step(const ControlOutputs& out, int self, int maneuver, SphereShared& shared);
/// At the start of `maneuver`: recompute ready_mask from ready_maneuver.
void begin_maneuver(SphereShared& shared, int maneuver);

}  // namespace spheres::sci
