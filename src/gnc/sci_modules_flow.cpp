// Built-in terminators (4.3.5, B.3.3), maneuver flow control (4.3.6, B.3.4), the multi-type
// thrusters_timed (4.3.7, B.3.5) and data sharing (telemetry, 4.4.2).
//
// The reference's modules keep their state in C statics reset at maneuverTime == 0 ("fragile");
// here the state is members reset by the framework (reset(), 4.3.1).
#include <cmath>

#include "sci_builtins.hpp"
#include "spheres/sci/module.hpp"

namespace spheres::sci::builtin {
namespace {

// Times are sums of control periods; compare with a margin far below 1 ms so that
// 0.1 + 0.1 + 0.1 counts as having reached 0.3.
constexpr double kTimeEps = 1e-9;

std::uint8_t others(const ContextBase& c) {
  return static_cast<std::uint8_t>(c.participants() & ~sphere_bit(c.sphere_id()));
}

SciMessage message(SciMessage::Type type, std::uint8_t to, const ContextBase& c) {
  SciMessage m;
  m.type = type;
  m.to_mask = to;
  m.test_time = c.test_time();
  m.maneuver = c.inputs().maneuver;
  return m;
}

// --- terminators --------------------------------------------------------------------------------

/// terminate_elapsed(endTime): ctrl.maneuverTime >= endTime (B.3.3).
class TerminateElapsed final : public TerminatorModule {
 public:
  explicit TerminateElapsed(const ParamValues& p) : time_(p.real("time")) {}
  void step(TerminatorContext& c) override {
    if (c.maneuver_time() + kTimeEps >= time_) c.terminate();
  }

 private:
  double time_;
};

/// terminate_clock(endTime): ctrl.testTime >= endTime (B.3.3).
class TerminateClock final : public TerminatorModule {
 public:
  explicit TerminateClock(const ParamValues& p) : time_(p.real("time")) {}
  void step(TerminatorContext& c) override {
    if (c.test_time() + kTimeEps >= time_) c.terminate();
  }

 private:
  double time_;
};

/// The terminate_commanded logic of B.3.3, shared with wait_for_all (B.3.4): act on a
/// send_terminate command once the test time reaches the commanded time, go to the commanded
/// maneuver, mark the command used; stay terminated for the rest of the maneuver.
class CommandedTermination {
 public:
  void reset() { acted_ = false; }
  template <class Ctx>
  void step(Ctx& c) {
    const SphereShared::Commanded& cmd = c.shared().commanded;
    if (cmd.valid) {
      if (c.test_time() + kTimeEps >= cmd.test_time) {
        c.terminate(cmd.maneuver);
        c.consume_commanded();
        acted_ = true;
        maneuver_ = cmd.maneuver;
      }
    } else if (acted_) {
      c.terminate(maneuver_);  // "occurs only if maneuver was unterminated"
    }
  }

 private:
  bool acted_ = false;
  int maneuver_ = kNextManeuver;
};

class TerminateCommanded final : public TerminatorModule {
 public:
  explicit TerminateCommanded(const ParamValues&) {}
  void reset() override { logic_.reset(); }
  void step(TerminatorContext& c) override { logic_.step(c); }

 private:
  CommandedTermination logic_;
};

/// terminate_hold_vel / terminate_hold_pos(threshold, holdTime) (B.3.3): |error| <= threshold
/// continuously for holdTime; leaving the threshold restarts the timer.
template <bool kVelocity>
class TerminateHold final : public TerminatorModule {
 public:
  explicit TerminateHold(const ParamValues& p) : threshold_(p.real("threshold")), hold_(p.real("hold_time")) {}
  void reset() override { entered_ = -1.0; }
  void step(TerminatorContext& c) override {
    const double e = kVelocity ? c.error().velocity.norm() : c.error().position.norm();
    if (e <= threshold_) {
      if (entered_ < 0.0) entered_ = c.maneuver_time();
      if (c.maneuver_time() - entered_ + kTimeEps >= hold_) c.terminate();
    } else {
      entered_ = -1.0;
    }
  }

 private:
  double threshold_, hold_;
  double entered_ = -1.0;
};
using TerminateHoldVel = TerminateHold<true>;
using TerminateHoldPos = TerminateHold<false>;

/// terminate_nreps(nreps): after nreps executions of the sequence in this maneuver (B.3.3).
class TerminateNreps final : public TerminatorModule {
 public:
  explicit TerminateNreps(const ParamValues& p) : count_(p.integer("count")) {}
  void reset() override { reps_ = 0; }
  void step(TerminatorContext& c) override {
    if (++reps_ >= count_) c.terminate();
  }

 private:
  int count_;
  int reps_ = 0;
};

/// terminate_ready(): every sphere of the test has signalled readiness (B.3.3 compares the
/// alive and ready counts; here the participants of the test against ctrl.fReady, this sphere
/// included once it signalled).
class TerminateReady final : public TerminatorModule {
 public:
  explicit TerminateReady(const ParamValues&) {}
  void step(TerminatorContext& c) override {
    if ((c.participants() & ~c.ready_now()) == 0) c.terminate();
  }
};

// --- flow control ---------------------------------------------------------------------------------

/// goto_maneuver(maneuverNum) (B.3.4): when terminating, go to that maneuver. Robust.
class GotoManeuver final : public FlowControlModule {
 public:
  explicit GotoManeuver(const ParamValues& p) : maneuver_(p.maneuver("maneuver")) {}
  void step(FlowControlContext& c) override {
    if (c.terminating()) c.set_next_maneuver(maneuver_);
  }

 private:
  int maneuver_;
};

/// delay_termination(delayTime) (B.3.4): once the flag is first raised, hold it down until
/// delayTime has passed, then raise it for good.
class DelayTermination final : public FlowControlModule {
 public:
  explicit DelayTermination(const ParamValues& p) : delay_(p.real("delay")) {}
  void reset() override { first_ = -1.0; }
  void step(FlowControlContext& c) override {
    if (c.terminating() && first_ < 0.0) first_ = c.maneuver_time();
    if (first_ >= 0.0) {
      if (c.maneuver_time() - first_ + kTimeEps >= delay_) c.terminate();
      else c.unterminate();
    }
  }

 private:
  double delay_;
  double first_ = -1.0;
};

/// `when`: start = on the maneuver's first step; terminate = the first step on which the modules
/// before this one raised the termination flag (the reference's fSendMsg argument).
class Trigger {
 public:
  explicit Trigger(const ParamValues& p) : on_terminate_(p.text("when") == "terminate") {}
  bool fires(const ContextBase& c) const { return !on_terminate_ || c.terminating(); }

 private:
  bool on_terminate_;
};

/// signal_ready(fSendMsg) (B.3.4): send DATA_READY to every other sphere once per maneuver.
class SignalReady final : public FlowControlModule {
 public:
  explicit SignalReady(const ParamValues& p) : when_(p) {}
  void reset() override { sent_ = false; }
  void step(FlowControlContext& c) override {
    if (sent_ || !when_.fires(c)) return;
    c.send(message(SciMessage::Ready, others(c), c));
    sent_ = true;
  }

 private:
  Trigger when_;
  bool sent_ = false;
};

/// send_terminate / force_terminate / force_next (B.3.4): one command to one sphere, sent once
/// per maneuver. The recipient acts at the sender's test time + delay (send_terminate through
/// terminate_commanded, force_terminate through its housekeeping) or, for force_next, when its
/// current maneuver ends.
template <SciMessage::Type kType>
class SendCommand final : public FlowControlModule {
 public:
  explicit SendCommand(const ParamValues& p)
      : when_(p), sphere_(p.integer("sphere")), maneuver_(p.maneuver("maneuver")),
        delay_(p.has("delay") ? p.real("delay") : 0.0) {}
  void reset() override { sent_ = false; }
  void step(FlowControlContext& c) override {
    if (sent_ || !when_.fires(c)) return;
    SciMessage m = message(kType, sphere_bit(sphere_), c);
    m.maneuver = maneuver_;
    m.delay = delay_;
    c.send(m);
    sent_ = true;
  }

 private:
  Trigger when_;
  int sphere_;
  int maneuver_;
  double delay_;
  bool sent_ = false;
};
using SendTerminate = SendCommand<SciMessage::TerminateCommand>;
using ForceTerminate = SendCommand<SciMessage::ForceTerminate>;
using ForceNext = SendCommand<SciMessage::ForceNext>;

/// wait_for_all(delayTime) (B.3.4): terminate all spheres together once every sphere's own
/// termination conditions were met. When the flag is first raised this sphere signals ready;
/// the flag is held down; once every participant is ready, the PADS master commands the others
/// to terminate at its test time + delayTime and terminates itself delayTime later; the others
/// act on that command (terminate_commanded).
/// Two deliberate differences from the printed source: it calls signal_ready(&fTerminate), an
/// address that is always non-zero, so it would signal on the first step — the text says
/// readiness is signalled "when it is first set", which is what is done here; and a non-master
/// acts on the master's command as soon as it has signalled itself (the master only commands once
/// everyone is ready), so one lost Ready between two non-masters cannot hang the test.
class WaitForAll final : public FlowControlModule {
 public:
  explicit WaitForAll(const ParamValues& p) : delay_(p.real("delay")) {}
  void reset() override {
    signalled_ = all_ready_ = commanded_sent_ = false;
    ready_since_ = -1.0;
    commanded_.reset();
  }
  void step(FlowControlContext& c) override {
    if (c.terminating() && !signalled_) {
      c.send(message(SciMessage::Ready, others(c), c));
      signalled_ = true;
    }
    c.unterminate();
    if (!signalled_) return;
    const std::uint8_t ready = static_cast<std::uint8_t>(c.shared().ready_mask | sphere_bit(c.sphere_id()));
    if ((c.participants() & ~ready) == 0) all_ready_ = true;

    if (c.is_pads_master()) {
      if (!all_ready_) return;
      if (!commanded_sent_) {
        if (others(c)) {
          SciMessage m = message(SciMessage::TerminateCommand, others(c), c);
          m.maneuver = kNextManeuver;
          m.delay = delay_;
          c.send(m);
        }
        commanded_sent_ = true;
        ready_since_ = c.maneuver_time();
      }
      if (c.maneuver_time() - ready_since_ + kTimeEps >= delay_) c.terminate();  // delay_termination
    } else {
      commanded_.step(c);
    }
  }

 private:
  double delay_;
  bool signalled_ = false, all_ready_ = false, commanded_sent_ = false;
  double ready_since_ = -1.0;
  CommandedTermination commanded_;
};

// --- multi-type and data sharing ------------------------------------------------------------------

/// thrusters_timed(thrusters, onTime) (4.3.7, B.3.5): fire the listed thrusters for onTime from
/// the maneuver's start, bypassing command, control and mixer. As in B.3.5 the valve command
/// is THR_DELAY + (onTime − maneuverTime) while maneuverTime < onTime + THR_DELAY, so that
/// the valves stay open for onTime plus the solenoid delay τ and the thrust lasts onTime
/// (Eq. 2.3); THR_DELAY is the vehicle's τ. Rounded to the nearest millisecond (the reference
/// truncates, which loses a millisecond to the rounding of 1000·(onTime − maneuverTime)).
class ThrustersTimed final : public MultiTypeModule {
 public:
  explicit ThrustersTimed(const ParamValues& p) : thrusters_(p.integers("thrusters")), on_time_(p.real("on_time")) {
    for (int id : thrusters_) mask_[static_cast<std::size_t>(id - 1)] = true;
  }
  void step(MultiTypeContext& c) override {
    const double tau = c.vehicle().solenoid_delay;
    const double t = c.maneuver_time();
    if (!(t + kTimeEps < on_time_ + tau)) return;
    const int ms = static_cast<int>(std::lround(1000.0 * (tau + on_time_ - t)));
    if (ms <= 0) return;
    for (std::size_t j = 0; j < mask_.size(); ++j)
      if (mask_[j]) c.set_on_time(static_cast<int>(j) + 1, ms);
  }

 private:
  std::vector<int> thrusters_;
  std::array<bool, kThrusterCount> mask_{};
  double on_time_;
};

/// telemetry(DATA_POS, SATk) (4.4.2): share this sphere's state estimate with the listed
/// spheres, every control step or every `period` seconds.
class Telemetry final : public DataSharingModule {
 public:
  explicit Telemetry(const ParamValues& p) : period_(p.real("period")) {
    for (int id : p.integers("to")) to_ = static_cast<std::uint8_t>(to_ | sphere_bit(id));
  }
  void reset() override { last_ = -1.0; }
  void step(DataSharingContext& c) override {
    const double t = c.maneuver_time();
    if (last_ >= 0.0 && t - last_ + kTimeEps < period_) return;
    SciMessage m = message(SciMessage::StateShare, to_, c);
    m.state = c.estimate();
    c.send(m);
    last_ = t;
  }

 private:
  double period_;
  std::uint8_t to_ = 0;
  double last_ = -1.0;
};

ParamDecl when_decl() {
  return ParamDecl::choice("when", {"start", "terminate"}, "start: on the first step; terminate: when the flag is first raised before it");
}

}  // namespace

void register_flow_modules(Registry& r) {
  constexpr double kDay = 86400.0;
  r.add(module_info<TerminateElapsed>("terminate_elapsed", "end when the maneuver time reaches a value",
                                      {ParamDecl::real("time", "s", 0.0, kDay, "maneuver time at which to end")}));
  r.add(module_info<TerminateClock>("terminate_clock", "end when the test time reaches a value",
                                    {ParamDecl::real("time", "s", 0.0, kDay, "test time at which to end")}));
  r.add(module_info<TerminateCommanded>("terminate_commanded", "end when another sphere's send_terminate says so", {}));
  r.add(module_info<TerminateHoldVel>(
      "terminate_hold_vel", "end when |velocity error| stayed within a threshold for a time",
      {ParamDecl::real("threshold", "m/s", 0.0, 10.0, "velocity error bound", true),
       ParamDecl::real("hold_time", "s", 0.0, kDay, "time the bound must hold continuously")}));
  r.add(module_info<TerminateHoldPos>(
      "terminate_hold_pos", "end when |position error| stayed within a threshold for a time",
      {ParamDecl::real("threshold", "m", 0.0, 10.0, "position error bound", true),
       ParamDecl::real("hold_time", "s", 0.0, kDay, "time the bound must hold continuously")}));
  r.add(module_info<TerminateNreps>("terminate_nreps", "end after a number of control steps",
                                    {ParamDecl::integer("count", "", 1, 100000000, "executions of the sequence")}));
  r.add(module_info<TerminateReady>("terminate_ready", "end when every sphere of the test has signalled ready", {}));

  ModuleInfo go = module_info<GotoManeuver>(
      "goto_maneuver", "when terminating, continue with the given maneuver",
      {ParamDecl::maneuver("maneuver", "", "maneuver number, name or next")});
  go.after_terminator = true;
  r.add(std::move(go));
  ModuleInfo delay = module_info<DelayTermination>(
      "delay_termination", "hold the termination flag down for a time after it is first raised",
      {ParamDecl::real("delay", "s", 0.0, kDay, "delay after the flag is first raised")});
  delay.after_terminator = true;
  r.add(std::move(delay));
  r.add(module_info<SignalReady>("signal_ready", "tell every other sphere this one is ready (once)", {when_decl()}));
  r.add(module_info<SendTerminate>(
      "send_terminate", "command another sphere to end its maneuver (it needs terminate_commanded)",
      {ParamDecl::sphere("sphere", "sphere commanded"),
       ParamDecl::maneuver("maneuver", "sphere", "its next maneuver: number, name or next"),
       ParamDecl::real("delay", "s", 0.0, 600.0, "act this long after sending (communication latency)"), when_decl()}));
  r.add(module_info<ForceTerminate>(
      "force_terminate", "end another sphere's maneuver through its housekeeping",
      {ParamDecl::sphere("sphere", "sphere commanded"),
       ParamDecl::maneuver("maneuver", "sphere", "its next maneuver: number, name or next"),
       ParamDecl::real("delay", "s", 0.0, 600.0, "act this long after sending (communication latency)"), when_decl()}));
  r.add(module_info<ForceNext>(
      "force_next", "set another sphere's next maneuver, taken when its maneuver ends",
      {ParamDecl::sphere("sphere", "sphere commanded"),
       ParamDecl::maneuver("maneuver", "sphere", "its next maneuver: number, name or next"), when_decl()}));
  ModuleInfo wait = module_info<WaitForAll>(
      "wait_for_all", "terminate all spheres together once each one's termination conditions are met",
      {ParamDecl::real("delay", "s", 0.0, 600.0, "PADS master: terminate this long after all are ready")});
  wait.after_terminator = true;
  r.add(std::move(wait));

  ModuleInfo timed = module_info<ThrustersTimed>(
      "thrusters_timed", "fire the listed thrusters for a time from the maneuver start (no command/control/mixer)",
      {ParamDecl::integer_list("thrusters", kThrusterCount, 1, kThrusterCount, "thruster numbers 1..12"),
       ParamDecl::real("on_time", "s", 0.0, 600.0, "thrust duration", true)});
  timed.writes = kWriteOnTimes;
  r.add(std::move(timed));
  ModuleInfo telemetry = module_info<Telemetry>(
      "telemetry", "share this sphere's state estimate with other spheres",
      {ParamDecl::sphere_list("to", "recipient spheres"),
       ParamDecl::real("period", "s", 0.0, 600.0, "seconds between messages; 0 = every control step").with_default(0.0)});
  telemetry.shares_state = true;
  telemetry.check = [](const ParamValues& p, const PlanCheckContext& c) {
    const double period = p.real("period");
    if (period > 0.0 && period < c.control_period)
      return "period " + std::to_string(period) + " s is shorter than the control period (" + std::to_string(c.control_period) +
             " s): messages go at most once per step (0 means every step)";
    return std::string();
  };
  r.add(std::move(telemetry));
}

}  // namespace spheres::sci::builtin
