// SCI modules (Ch. 4.3): the module base classes and the per-kind step contexts.
//
// A module is one of the kinds of 4.3.2–4.3.7. It derives from the base of its kind and
// implements step(<Kind>Context&); the context grants exactly what that kind may write:
//
//   kind          may write                                       rule
//   command       target, error (find_error)                      4.3.2 rules 1–2
//   controller    control array (force global, torque body)       4.3.3 rule 1
//                 + a control-frequency request (4.1)
//   mixer         thruster on-times [ms]                          4.3.4 rule 1
//                 + a control-frequency request
//   terminator    the termination flag (raise only), the next     4.3.5 rules 1–2
//                 maneuver with it, "commanded termination used"  (terminate_commanded, B.3.3)
//   flow control  termination flag (raise and clear), next        4.3.6
//                 maneuver, messages to other spheres
//   data sharing  messages to other spheres                       (telemetry, 4.4.2)
//   multi-type    everything (it declares which, 4.3.7)
//
// Calling a write the kind does not grant is a compile error (static_assert). The framework
// calls reset() on every module of a maneuver when the maneuver starts, so the universal module
// rule of 4.3.1 ("re-initialise statics at maneuverTime == 0") is a guarantee: keep per-maneuver
// state in members and reinitialise it in reset(); no module is fragile.
//
// Header-only: a plugin derives from these without linking any spheres symbol.
#pragma once

#include <array>
#include <cstdint>

#include "spheres/sci/types.hpp"

namespace spheres::sci {

/// Output groups a module can write in one step (bit mask).
enum WriteBits : unsigned {
  kWriteTarget = 1U << 0,         ///< ControlOutputs::target
  kWriteError = 1U << 1,          ///< ControlOutputs::error (through find_error)
  kWriteControl = 1U << 2,        ///< ControlOutputs::control
  kWriteOnTimes = 1U << 3,        ///< ControlOutputs::on_times_ms
  kWriteTermination = 1U << 4,    ///< raise terminate, set next_maneuver, consumed_command
  kWriteUntermination = 1U << 5,  ///< clear terminate (delay_termination, wait_for_all)
  kWriteSend = 1U << 6,           ///< outbox
  kWriteFrequency = 1U << 7,      ///< control_frequency request
  kWriteAll = (1U << 8) - 1,
};

constexpr unsigned kCommandWrites = kWriteTarget | kWriteError;
constexpr unsigned kControllerWrites = kWriteControl | kWriteFrequency;
constexpr unsigned kMixerWrites = kWriteOnTimes | kWriteFrequency;
constexpr unsigned kTerminatorWrites = kWriteTermination;
constexpr unsigned kFlowControlWrites = kWriteTermination | kWriteUntermination | kWriteSend;
constexpr unsigned kDataSharingWrites = kWriteSend;
constexpr unsigned kMultiTypeWrites = kWriteAll;

/// What a module of `kind` may write.
constexpr unsigned allowed_writes(ModuleKind kind) {
  switch (kind) {
    case ModuleKind::Command: return kCommandWrites;
    case ModuleKind::Controller: return kControllerWrites;
    case ModuleKind::Mixer: return kMixerWrites;
    case ModuleKind::Terminator: return kTerminatorWrites;
    case ModuleKind::FlowControl: return kFlowControlWrites;
    case ModuleKind::DataSharing: return kDataSharingWrites;
    case ModuleKind::MultiType: return kMultiTypeWrites;
  }
  return 0;
}

namespace detail {
/// One module's view of the step in progress (framework-owned).
struct StepFrame {
  const ControlInputs* in = nullptr;
  ControlOutputs* out = nullptr;
  unsigned written = 0;  ///< WriteBits the module used through its context
};
}  // namespace detail

/// Read access common to every kind: the inputs and what earlier modules of this step wrote.
class ContextBase {
 public:
  explicit ContextBase(detail::StepFrame& frame) : f_(frame) {}
  ContextBase(const ContextBase&) = delete;
  ContextBase& operator=(const ContextBase&) = delete;

  const ControlInputs& inputs() const { return *f_.in; }
  const State& estimate() const { return f_.in->estimate; }
  const SphereShared& shared() const { return f_.in->shared; }
  const VehicleModel& vehicle() const { return f_.in->vehicle; }
  int sphere_id() const { return f_.in->sphere_id; }
  double test_time() const { return f_.in->test_time; }
  double maneuver_time() const { return f_.in->maneuver_time; }
  double spheres_time() const { return f_.in->spheres_time; }  ///< sys.spheresTime [s]
  double control_period() const { return f_.in->control_period; }

  const State& target() const { return f_.out->target; }
  const State& error() const { return f_.out->error; }
  const Vec6& control() const { return f_.out->control; }
  const std::array<int, kThrusterCount>& on_times() const { return f_.out->on_times_ms; }
  bool terminating() const { return f_.out->terminate; }
  int next_maneuver() const { return f_.out->next_maneuver; }
  const Outbox& outbox() const { return f_.out->outbox; }

  /// Spheres in the test; this sphere always counts.
  std::uint8_t participants() const {
    return static_cast<std::uint8_t>(f_.in->shared.participants | sphere_bit(f_.in->sphere_id));
  }
  /// The PADS master (sys.fPadsMaster): as given, else the lowest participant.
  int pads_master() const {
    if (f_.in->pads_master >= 1 && f_.in->pads_master <= kMaxSpheres) return f_.in->pads_master;
    for (int k = 1; k <= kMaxSpheres; ++k)
      if (participants() & sphere_bit(k)) return k;
    return f_.in->sphere_id;
  }
  bool is_pads_master() const { return pads_master() == f_.in->sphere_id; }
  /// ctrl.fReady now: the shared mask plus this sphere's own bit if it sends Ready in this step.
  std::uint8_t ready_now() const {
    std::uint8_t m = f_.in->shared.ready_mask;
    for (const SciMessage& msg : f_.out->outbox)
      if (msg.type == SciMessage::Ready) m = static_cast<std::uint8_t>(m | sphere_bit(f_.in->sphere_id));
    return m;
  }

 protected:
  ControlOutputs& out() { return *f_.out; }
  void mark(unsigned bits) { f_.written |= bits; }

 private:
  detail::StepFrame& f_;
};

/// The context of a module kind whose writes are `Allowed` (WriteBits).
template <unsigned Allowed>
class Context : public ContextBase {
 public:
  using ContextBase::ContextBase;
  static constexpr unsigned kAllowed = Allowed;

  // --- command (4.3.2) ----------------------------------------------------------------------
  /// Rule 1: write the desired state (ctrl.stateTarget). Partial updates: copy target(), edit, set.
  void set_target(const State& t) {
    static_assert(Allowed & kWriteTarget, "only command and multi-type modules write the target (4.3.2)");
    out().target = t;
    mark(kWriteTarget);
  }
  /// Rule 2: find_error(...) of B.3.6 on the current target and the estimate.
  void find_error() {
    static_assert(Allowed & kWriteError, "only command and multi-type modules call find_error (4.3.2)");
    out().error = sci::find_error(out().target, estimate());
    mark(kWriteError);
  }

  // --- controller (4.3.3) -------------------------------------------------------------------
  /// Force in the global frame (FORCE_X..Z of Table B.2) [N].
  void set_force(const Vec3& f) {
    static_assert(Allowed & kWriteControl, "only controller and multi-type modules write the control array (4.3.3)");
    out().control.template head<3>() = f;  // `template`: out() depends on the context type
    mark(kWriteControl);
  }
  /// Torque in the body frame (TORQUE_X..Z) [N m].
  void set_torque(const Vec3& m) {
    static_assert(Allowed & kWriteControl, "only controller and multi-type modules write the control array (4.3.3)");
    out().control.template tail<3>() = m;
    mark(kWriteControl);
  }
  void set_control(const Vec6& c) {
    static_assert(Allowed & kWriteControl, "only controller and multi-type modules write the control array (4.3.3)");
    out().control = c;
    mark(kWriteControl);
  }
  /// Ask the executive to change the control frequency (4.1: "can be changed at any time by the
  /// control algorithm"). Outside 1..25 Hz the request is refused and false returned.
  bool request_control_frequency(int hz) {
    static_assert(Allowed & kWriteFrequency, "this module kind may not change the control frequency");
    if (hz < kMinControlFrequency || hz > kMaxControlFrequency) return false;
    out().control_frequency = hz;
    mark(kWriteFrequency);
    return true;
  }

  // --- mixer (4.3.4) ------------------------------------------------------------------------
  /// Rule 1: integer-millisecond on-time of thruster `id` (1..12); negative values count as 0.
  void set_on_time(int id, int ms) {
    static_assert(Allowed & kWriteOnTimes, "only mixer and multi-type modules write thruster on-times (4.3.4)");
    if (id < 1 || id > kThrusterCount) return;
    out().on_times_ms[static_cast<std::size_t>(id - 1)] = ms < 0 ? 0 : ms;
    mark(kWriteOnTimes);
  }
  void set_on_times(const std::array<int, kThrusterCount>& ms) {
    static_assert(Allowed & kWriteOnTimes, "only mixer and multi-type modules write thruster on-times (4.3.4)");
    for (std::size_t i = 0; i < ms.size(); ++i) out().on_times_ms[i] = ms[i] < 0 ? 0 : ms[i];
    mark(kWriteOnTimes);
  }

  // --- terminator (4.3.5) and flow control (4.3.6) ------------------------------------------
  /// Rule 2: *fTerminate = TRUE; with a maneuver number, ctrl.nextManeuver as well.
  void terminate(int next = kNextManeuver) {
    static_assert(Allowed & kWriteTermination, "only terminator, flow-control and multi-type modules terminate (4.3.5)");
    out().terminate = true;
    if (next != kNextManeuver) out().next_maneuver = next;
    mark(kWriteTermination);
  }
  /// ctrl.nextManeuver (goto_maneuver): where housekeeping goes when the maneuver ends.
  void set_next_maneuver(int next) {
    static_assert(Allowed & kWriteTermination, "only terminator, flow-control and multi-type modules set the next maneuver");
    out().next_maneuver = next;
    mark(kWriteTermination);
  }
  /// The commanded termination in shared() was acted on (ctrl.commandedManeuver = FALSE, B.3.3).
  void consume_commanded() {
    static_assert(Allowed & kWriteTermination, "only terminator, flow-control and multi-type modules consume commands");
    out().consumed_command = true;
    mark(kWriteTermination);
  }
  /// *fTerminate = FALSE (delay_termination, wait_for_all: B.3.4).
  void unterminate() {
    static_assert(Allowed & kWriteUntermination, "only flow-control and multi-type modules clear the termination flag (4.3.6)");
    out().terminate = false;
    mark(kWriteUntermination);
  }
  /// Queue a message (the reference's send_command). False if the outbox is full.
  bool send(const SciMessage& m) {
    static_assert(Allowed & kWriteSend, "only flow-control, data-sharing and multi-type modules send messages");
    mark(kWriteSend);
    return out().outbox.push(m);
  }
};

using CommandContext = Context<kCommandWrites>;
using ControllerContext = Context<kControllerWrites>;
using MixerContext = Context<kMixerWrites>;
using TerminatorContext = Context<kTerminatorWrites>;
using FlowControlContext = Context<kFlowControlWrites>;
using DataSharingContext = Context<kDataSharingWrites>;
using MultiTypeContext = Context<kMultiTypeWrites>;

class Maneuver;
class Module;

/// Runs one module once on the given inputs and outputs, without the framework's per-step
/// clearing: for unit tests of a module on a fake context. Returns the WriteBits it used
/// through its context. Defined in spheres_gnc.
unsigned step_module(Module& module, const ControlInputs& in, ControlOutputs& out);

/// Base of every module. Derive from the base of your kind below, not from this.
class Module {
 public:
  Module() = default;
  Module(const Module&) = delete;
  Module& operator=(const Module&) = delete;
  virtual ~Module() = default;
  virtual ModuleKind kind() const = 0;
  /// Called by the framework for every module of a maneuver when it starts (4.3.1).
  virtual void reset() {}

 private:
  friend class Maneuver;
  friend unsigned step_module(Module&, const ControlInputs&, ControlOutputs&);
  virtual void run(detail::StepFrame& frame) = 0;
};

/// Base of the modules of one kind: implement step(Ctx&).
template <ModuleKind K, unsigned W>
class ModuleOf : public Module {
 public:
  using ContextType = Context<W>;
  static constexpr ModuleKind kKind = K;
  ModuleKind kind() const final { return K; }
  /// One execution of the module sequence at the control frequency. Must not allocate.
  virtual void step(ContextType& ctx) = 0;

 private:
  void run(detail::StepFrame& frame) final {
    ContextType ctx(frame);
    step(ctx);
  }
};

using CommandModule = ModuleOf<ModuleKind::Command, kCommandWrites>;
using ControllerModule = ModuleOf<ModuleKind::Controller, kControllerWrites>;
using MixerModule = ModuleOf<ModuleKind::Mixer, kMixerWrites>;
using TerminatorModule = ModuleOf<ModuleKind::Terminator, kTerminatorWrites>;
using FlowControlModule = ModuleOf<ModuleKind::FlowControl, kFlowControlWrites>;
using DataSharingModule = ModuleOf<ModuleKind::DataSharing, kDataSharingWrites>;
using MultiTypeModule = ModuleOf<ModuleKind::MultiType, kMultiTypeWrites>;

}  // namespace spheres::sci
