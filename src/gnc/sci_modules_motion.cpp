// Built-in command, controller and mixer modules (4.3.2–4.3.4, B.3.1–B.3.2).
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "sci_builtins.hpp"
#include "spheres/gnc/pulse_modulation.hpp"
#include "spheres/gnc/thruster_mixing.hpp"
#include "spheres/gnc/thruster_output.hpp"
#include "spheres/math/quaternion.hpp"
#include "spheres/sci/module.hpp"

namespace spheres::sci::builtin {
namespace {

constexpr double kPositionLimit = 100.0;  // [m] sanity bound on any commanded coordinate

// --- commands (4.3.2, B.3.1) --------------------------------------------------------------------

State hold(const Vec3& position, const Quaternion& q) {
  State t;  // velocity and rate targets zero (B.3.1)
  t.position = position;
  t.attitude = q;
  return t;
}

/// regulate(): capture position and attitude on the maneuver's first step and hold them
/// (B.3.1 "capture the initial position and attitude"). The reference is fragile (a static
/// target set at maneuverTime == 0); here the capture is re-armed by reset().
class Regulate final : public CommandModule {
 public:
  explicit Regulate(const ParamValues&) {}
  void reset() override { captured_ = false; }
  void step(CommandContext& c) override {
    if (!captured_) {
      target_ = hold(c.estimate().position, normalized(c.estimate().attitude));
      captured_ = true;
    }
    c.set_target(target_);
    c.find_error();
  }

 private:
  State target_;
  bool captured_ = false;
};

/// regulate_specified(position, quaternion) (B.3.1).
class RegulateSpecified final : public CommandModule {
 public:
  explicit RegulateSpecified(const ParamValues& p) : target_(hold(p.vec3("position"), p.quaternion("quaternion"))) {}
  void step(CommandContext& c) override {
    c.set_target(target_);
    c.find_error();
  }

 private:
  State target_;
};

Vec3 on_circle(const Vec3& center, double radius, double angle) {
  return center + radius * Vec3(std::cos(angle), std::sin(angle), 0.0);
}

/// regulate_polar(radius, angle, center, quaternion): the polar point (radius, angle, 0) about
/// `center`, angle from the global x axis (4.3.2).
class RegulatePolar final : public CommandModule {
 public:
  explicit RegulatePolar(const ParamValues& p)
      : target_(hold(on_circle(p.vec3("center"), p.real("radius"), p.real("angle")), p.quaternion("quaternion"))) {}
  void step(CommandContext& c) override {
    c.set_target(target_);
    c.find_error();
  }

 private:
  State target_;
};

/// Target on a circle about `center` in a plane z = center.z at polar angle φ, moving at
/// angular rate Ω (counter-clockwise about +z for Ω > 0). The attitude has the body z axis on
/// the global z axis and the body x axis pointing at the centre (4.3.2): a rotation about z by
/// ψ = φ + π, so that Θ(q)ᵀ e_x = (cos ψ, sin ψ, 0) = −(cos φ, sin φ, 0).
State circle_target(const Vec3& center, double radius, double phi, double omega) {
  State t;
  t.position = on_circle(center, radius, phi);
  t.velocity = radius * omega * Vec3(-std::sin(phi), std::cos(phi), 0.0);
  t.attitude = from_axis_angle(Vec3::UnitZ(), phi + kPi);
  t.rate = Vec3(0.0, 0.0, omega);  // body z = global z, so the body rate is Ω about z
  return t;
}

/// circle_z(radius, center, start_angle, period): φ(t) = 2π t/T + start_angle with t the
/// maneuver time (4.3.2). Erratum: the printed equations read x = r sin φ, y = r cos φ without
/// the centre; that contradicts the text ("startAngle ... offset from the global frame x-axis",
/// the centre (circleX, circleY, circleZ)) and Example 4.4.2, where regulate_polar(r, 0) leads
/// into circle_z(start 0). Here x = cx + r cos φ, y = cy + r sin φ, z = cz, so circle_z at
/// t = 0 starts exactly where regulate_polar(radius, start_angle) holds. The target also
/// carries the trajectory's velocity rΩ and body rate Ω (feed-forward for the PD laws).
class CircleZ final : public CommandModule {
 public:
  explicit CircleZ(const ParamValues& p)
      : radius_(p.real("radius")), center_(p.vec3("center")), start_(p.real("start_angle")),
        omega_(kTwoPi / p.real("period")) {}
  void step(CommandContext& c) override {
    c.set_target(circle_target(center_, radius_, omega_ * c.maneuver_time() + start_, omega_));
    c.find_error();
  }

 private:
  double radius_;
  Vec3 center_;
  double start_;
  double omega_;
};

/// circle_z_lag(radius, center, lag_angle, leader): the point of the circle at the leader's
/// current polar angle plus lag_angle ("the desired angular offset in the polar frame from the
/// current angular position of the leader", 4.3.2), from the leader's shared state (telemetry).
/// The leader's angle is propagated at its own angular rate over the age of its message (the
/// receiver's spheresTime minus the sender's, both the test-bed clock of B.2.3; at most 1 s), and
/// its angular rate is fed forward. Without leader data yet the follower
/// holds the circle point at its own angle.
class CircleZLag final : public CommandModule {
 public:
  explicit CircleZLag(const ParamValues& p)
      : radius_(p.real("radius")), center_(p.vec3("center")), lag_(p.real("lag_angle")), leader_(p.integer("leader")) {}
  void step(CommandContext& c) override {
    const SphereShared& sh = c.shared();
    double phi, omega = 0.0;
    if (sh.peer_valid[static_cast<std::size_t>(leader_)]) {
      const State& L = sh.peer_state[static_cast<std::size_t>(leader_)];
      const Vec3 d = L.position - center_;
      const double r2 = d.x() * d.x() + d.y() * d.y();
      if (r2 > 1e-12) omega = (d.x() * L.velocity.y() - d.y() * L.velocity.x()) / r2;  // (d × v)_z / |d|²
      const double age = std::clamp(c.spheres_time() - sh.peer_time[static_cast<std::size_t>(leader_)], 0.0, 1.0);
      phi = std::atan2(d.y(), d.x()) + omega * age + lag_;
    } else {
      const Vec3 d = c.estimate().position - center_;
      phi = std::atan2(d.y(), d.x());
    }
    c.set_target(circle_target(center_, radius_, phi, omega));
    c.find_error();
  }

 private:
  double radius_;
  Vec3 center_;
  double lag_;
  int leader_;
};

// --- controllers (4.3.3, B.3.2) -----------------------------------------------------------------

Vec3 mask(const std::vector<bool>& f) { return {f[0] ? 1.0 : 0.0, f[1] ? 1.0 : 0.0, f[2] ? 1.0 : 0.0}; }

/// control_position_PD(gainPos, gainVel) (B.3.2): force in the global frame, per-axis enable
/// flags (the reference's ctrl.fEnablePosX..Z / fEnableVelX..Z) as parameters.
/// Sign: B.3.2 prints F = −(kp·e_r + kd·e_v), but with find_error's e = target − state (B.3.6)
/// that would push away from the target; one of the two listings has its sign flipped. With the
/// find_error convention kept, the stable law is F = kp·e_r + kd·e_v.
class ControlPositionPD final : public ControllerModule {
 public:
  explicit ControlPositionPD(const ParamValues& p)
      : kp_(p.real("gain_pos")), kd_(p.real("gain_vel")), en_pos_(mask(p.flags("enable_pos"))),
        en_vel_(mask(p.flags("enable_vel"))) {}
  void step(ControllerContext& c) override {
    const State& e = c.error();
    c.set_force(kp_ * en_pos_.cwiseProduct(e.position) + kd_ * en_vel_.cwiseProduct(e.velocity));
  }

 private:
  double kp_, kd_;
  Vec3 en_pos_, en_vel_;
};

/// control_attitude_NLPD(gainAng, gainRate) (4.3.3): a PD law on the rotation of the
/// find_error quaternion q_e = q_d * q⁻¹ (B.3.6). Θ(q_e) = Θ(q_d)Θ(q)ᵀ maps the current body
/// frame to the desired one, so its axis n is the same in both and body-fixed: turning the body
/// by +θ about n reaches the target. τ = kp·θ·n + kd·(ω_d − ω), with θ = 2·atan2(|q_e,v|, q_e4)
/// after choosing the sign with q_e4 ≥ 0 (the shorter way round). Non-linear in q (the
/// proportional term is the angle itself, not 2 sin(θ/2)). Per-axis enable flags as the
/// reference's ctrl.fEnableAngX..Z / fEnableRateX..Z.
///
/// Rate limit (max_rate; not in the reference): the two terms balance at ω − ω_d =
/// (kp/kd)·θ·n, the rate the angle term demands. With the shipped gains (0.03, 0.06) a 180° turn
/// demands π/2 = 1.57 rad/s, beyond the gyros' ±50°/s = 0.873 rad/s (Section 3.2.1), and the
/// estimator loses its rate measurement. The angle term is therefore clamped so that the demand
/// never exceeds max_rate: θ·n is scaled down to |θ| ≤ max_rate·kd/kp (the direction is kept, so
/// the turn stays about the error axis). While |θ| is beyond that, the law is a pure rate loop
/// holding max_rate along n; closer in it is the unmodified PD law. The default 0.6 rad/s (34°/s)
/// leaves the gyros 0.27 rad/s (31 %) of margin: the rate loop is first order (time constant J/kd
/// = 0.36 s about z for the flight unit, 3.6 control periods at 10 Hz) and does not overshoot the
/// demand, but the estimate's rate noise, the pulse quantisation and a target rate ω_d add to it.
class ControlAttitudeNLPD final : public ControllerModule {
 public:
  explicit ControlAttitudeNLPD(const ParamValues& p)
      : kp_(p.real("gain_angle")), kd_(p.real("gain_rate")), en_ang_(mask(p.flags("enable_angle"))),
        en_rate_(mask(p.flags("enable_rate"))), max_angle_(kp_ > 0.0 ? p.real("max_rate") * kd_ / kp_ : 0.0) {}
  void step(ControllerContext& c) override {
    const State& e = c.error();
    Vec4 qe = e.attitude.v;
    if (qe[3] < 0.0) qe = -qe;
    const Vec3 v = qe.head<3>();
    const double s = v.norm();
    Vec3 rotation = Vec3::Zero();  // θ n
    if (s > 1e-15) {
      const double angle = 2.0 * std::atan2(s, qe[3]);
      // kd = 0 has no rate term to balance against: nothing to limit.
      const double limited = kd_ > 0.0 ? std::min(angle, max_angle_) : angle;
      rotation = (limited / s) * v;
    }
    c.set_torque(kp_ * en_ang_.cwiseProduct(rotation) + kd_ * en_rate_.cwiseProduct(e.rate));
  }

 private:
  double kp_, kd_;
  Vec3 en_ang_, en_rate_;
  double max_angle_;  ///< [rad] largest angle the proportional term sees: max_rate·kd/kp
};

// --- mixer (4.3.4) ------------------------------------------------------------------------------

/// mix_simple(minPulseWidth) (4.3.4): the global-frame force is turned into the body frame with
/// Θ(q) of the estimate (Eq. 3.3), the body wrench into the six pair forces with the mixing
/// matrix M (Eq. 2.14/2.24, about the body origin: the reference's "simple model of the thruster
/// geometry"), each pair force into one thruster, and each thruster force into an integer-ms
/// on-time by pulse modulation (Eqs. 2.4/2.5, saturating at the control period) with the
/// minimum pulse as deadband. A thruster that was open for the whole previous period has no
/// solenoid delay in this one (Eq. 2.3).
class MixSimple final : public MixerModule {
 public:
  explicit MixSimple(const ParamValues& p) : output_(p.integer("min_pulse_ms")) {}
  void reset() override { output_.reset(); }
  void step(MixerContext& c) override {
    const VehicleModel& v = c.vehicle();
    // M depends only on the thruster geometry: inverted again only when that changes, not at
    // every control job (the 6×6 inverse was most of this module's cost). Same M, same bits.
    if (!have_mixing_ || !same_geometry(v)) {
      mixing_ = gnc::pair_mixing(v);
      thrusters_ = v.thrusters;
      pairs_ = v.pairs;
      have_mixing_ = true;
    }
    const Vec6 wrench = gnc::body_wrench(c.estimate().attitude, c.control());
    const ThrusterVector force = gnc::split_pairs(v, gnc::pair_forces(mixing_, wrench));
    c.set_on_times(output_.on_times(force, v, c.control_period()));
  }

 private:
  bool same_geometry(const VehicleModel& v) const {
    for (std::size_t j = 0; j < thrusters_.size(); ++j)
      if (thrusters_[j].position != v.thrusters[j].position || thrusters_[j].direction != v.thrusters[j].direction) return false;
    for (std::size_t i = 0; i < pairs_.size(); ++i)
      if (pairs_[i].positive != v.pairs[i].positive || pairs_[i].negative != v.pairs[i].negative) return false;
    return true;
  }
  gnc::ThrusterOutput output_;
  gnc::PairMixing mixing_;  // about the body origin, for the geometry below
  std::array<Thruster, kThrusterCount> thrusters_{};
  std::array<ThrusterPair, kPairCount> pairs_{};
  bool have_mixing_ = false;
};

// --- plan checks (plan_checks.hpp): what each module's parameters must satisfy in this room ----

std::string target_check(const char* what, const Vec3& p, const PlanCheckContext& c) {
  const std::string why = c.outside(p);
  return why.empty() ? why : std::string(what) + ": " + why;
}

// A circle in the plane z = center.z: its extreme points on x and y must fit the volume.
std::string circle_check(const ParamValues& p, const PlanCheckContext& c) {
  const Vec3 center = p.vec3("center");
  const double r = p.real("radius");
  for (const Vec3& d : {Vec3(r, 0, 0), Vec3(-r, 0, 0), Vec3(0, r, 0), Vec3(0, -r, 0)})
    if (std::string why = target_check("the circle (radius and center)", center + d, c); !why.empty()) return why;
  return "";
}

ModuleInfo with_check(ModuleInfo info, PlanCheck check) {
  info.check = std::move(check);
  return info;
}

}  // namespace

void register_motion_modules(Registry& r) {
  const double L = kPositionLimit;
  r.add(module_info<Regulate>("regulate", "hold the position and attitude captured at the maneuver's start", {}));
  r.add(with_check(module_info<RegulateSpecified>(
                        "regulate_specified", "hold a given position and attitude",
                        {ParamDecl::vector("position", 3, "m", -L, L, "desired position, global frame"),
                         ParamDecl::quaternion("quaternion", "desired attitude, scalar last")}),
                    [](const ParamValues& p, const PlanCheckContext& c) {
                      return target_check("position", p.vec3("position"), c);
                    }));
  r.add(with_check(module_info<RegulatePolar>(
      "regulate_polar", "hold the polar point (radius, angle, 0) about a centre and an attitude",
      {ParamDecl::real("radius", "m", 0.0, 10.0, "distance from the centre in the x-y plane"),
       ParamDecl::real("angle", "rad", -2 * kTwoPi, 2 * kTwoPi, "polar angle from the global x axis"),
       ParamDecl::vector("center", 3, "m", -L, L, "origin of the polar frame, global"),
       ParamDecl::quaternion("quaternion", "desired attitude, scalar last")}),
      [](const ParamValues& p, const PlanCheckContext& c) {
        return target_check("the polar point (radius, angle, center)",
                            on_circle(p.vec3("center"), p.real("radius"), p.real("angle")), c);
      }));
  r.add(with_check(module_info<CircleZ>(
      "circle_z", "circle in the x-y plane, body x towards the centre, body z on global z",
      {ParamDecl::real("radius", "m", 0.0, 10.0, "circle radius", true),
       ParamDecl::vector("center", 3, "m", -L, L, "circle centre, global"),
       ParamDecl::real("start_angle", "rad", -2 * kTwoPi, 2 * kTwoPi, "polar angle at maneuver time 0, from global x"),
       ParamDecl::real("period", "s", 0.0, 3600.0, "time for one revolution (counter-clockwise about +z)", true)}),
      [](const ParamValues& p, const PlanCheckContext& c) {
        // Sampled less than twice per revolution the target jumps around the circle (Nyquist).
        if (p.real("period") < 2.0 * c.control_period)
          return "period " + std::to_string(p.real("period")) + " s is shorter than two control periods (" +
                 std::to_string(2.0 * c.control_period) + " s): the target would jump around the circle";
        return circle_check(p, c);
      }));
  r.add(with_check(module_info<CircleZLag>(
      "circle_z_lag", "circle point at the leader's polar angle plus an offset (from its shared state)",
      {ParamDecl::real("radius", "m", 0.0, 10.0, "circle radius", true),
       ParamDecl::vector("center", 3, "m", -L, L, "circle centre, global"),
       ParamDecl::real("lag_angle", "rad", -2 * kTwoPi, 2 * kTwoPi, "polar angle added to the leader's"),
       ParamDecl::sphere("leader", "sphere whose shared state is tracked (it must send telemetry)")}),
      [](const ParamValues& p, const PlanCheckContext& c) {
        const int leader = p.integer("leader");
        if (leader == c.sphere) return std::string("sphere ") + std::to_string(leader) + " cannot follow itself";
        if (!c.hears_state_from(leader))
          return "leader sphere " + std::to_string(leader) + " never sends its state to sphere " + std::to_string(c.sphere) +
                 " (give the leader a telemetry module with to: [" + std::to_string(c.sphere) + "])";
        return circle_check(p, c);
      }));
  r.add(module_info<ControlPositionPD>(
      "control_position_pd", "PD position/velocity law, force in the global frame",
      {ParamDecl::real("gain_pos", "N/m", 0.0, 100.0, "position gain"),
       ParamDecl::real("gain_vel", "N s/m", 0.0, 100.0, "velocity gain"),
       ParamDecl::flags("enable_pos", 3, "position control on the global x, y, z axes").with_default_vector({1, 1, 1}),
       ParamDecl::flags("enable_vel", 3, "velocity control on the global x, y, z axes").with_default_vector({1, 1, 1})}));
  r.add(module_info<ControlAttitudeNLPD>(
      "control_attitude_nlpd", "non-linear PD attitude law on the error quaternion, torque in the body frame",
      {ParamDecl::real("gain_angle", "N m/rad", 0.0, 10.0, "angle gain"),
       ParamDecl::real("gain_rate", "N m s/rad", 0.0, 10.0, "rate gain"),
       ParamDecl::flags("enable_angle", 3, "angle control about the body x, y, z axes").with_default_vector({1, 1, 1}),
       ParamDecl::flags("enable_rate", 3, "rate control about the body x, y, z axes").with_default_vector({1, 1, 1}),
       ParamDecl::real("max_rate", "rad/s", 0.0, 10.0,
                       "largest rate the angle term demands (kp/kd·θ clamped); default inside the 0.873 rad/s gyro range",
                       true)
           .with_default(0.6)}));
  r.add(with_check(module_info<MixSimple>(
      "mix_simple", "global force -> body, mixing matrix M, pulse modulation with a minimum pulse",
      {ParamDecl::integer("min_pulse_ms", "ms", 0, 1000, "on-times shorter than this are not fired (deadband)")}),
      [](const ParamValues& p, const PlanCheckContext& c) {
        // On-times are at most one control period (2.4.1): a larger minimum fires nothing.
        const double period_ms = 1000.0 * c.control_period;
        if (p.integer("min_pulse_ms") > period_ms)
          return "min_pulse_ms " + std::to_string(p.integer("min_pulse_ms")) + " is longer than the control period (" +
                 std::to_string(static_cast<int>(std::lround(period_ms))) + " ms): no thruster would ever fire";
        return std::string();
      }));
}

}  // namespace spheres::sci::builtin
