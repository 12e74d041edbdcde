#include "spheres/plant/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#include <ode/ode.h>

#include "spheres/plant/free_flight.hpp"

namespace spheres::plant {
namespace {

constexpr double kG = 9.80665;          // standard gravity [m/s²]
constexpr int kMaxContacts = 4;         // per colliding pair
constexpr double kContactMargin = 0.002;  // [m] start asking ODE for contacts this close

// ODE stores (w, x, y, z) with the rotation body → world; ours is scalar last with Θ = global → body.
// The same axis-angle gives q_ours = [x y z w] (App. A.7 vs ODE's Hamilton quaternion).
Quaternion from_ode(const dReal* q) { return normalized(Quaternion(q[1], q[2], q[3], q[0])); }
void to_ode(const Quaternion& q, dQuaternion out) {
  out[0] = q.q4();
  out[1] = q.q1();
  out[2] = q.q2();
  out[3] = q.q3();
}
Vec3 vec(const dReal* v) { return {v[0], v[1], v[2]}; }

}  // namespace

struct World::Impl {
  struct Sphere {
    dBodyID body = nullptr;
    dGeomID geom = nullptr;
    Vec3 com = Vec3::Zero();     // body frame, from the body origin
    double radius = 0.1;
    double mass = 1.0;
    Mat3 inertia = Mat3::Identity();      // about the centre of mass, body axes
    Mat3 inertia_inv = Mat3::Identity();
    bool near_contact = false;            // this step: a wall or a sphere within the contact margin
    // A free body whose centre of mass accelerates by at most wall_accel [m/s²] (0: no force; the
    // thrusters' body-fixed force F gives |F|/m in any attitude): up to this step (exclusive) no
    // wall can come within the contact margin of it (-1: not known). Forgotten when a larger force,
    // or any global one, acts on it.
    std::int64_t clear_until = -1;
    double wall_accel = 0.0;
    // Where the body's state lives: in ODE's body (in_ode: near a contact, always on the lab table)
    // or in `free` (flying free). It moves only when the body changes sides, so a body far from
    // everything never pays for ODE's setters (each one recomputes its rotation matrix and moves
    // its geometry) nor its getters.
    bool in_ode = true;
    FreeBody free;
    // This step's wrench on a free body: the thrusters' in the body frame (torque about the CoM),
    // and in the global frame what ODE's accumulators held when the body was taken from ODE.
    Vec3 body_force = Vec3::Zero(), body_torque = Vec3::Zero();
    Vec3 force = Vec3::Zero(), torque = Vec3::Zero();
    // The plant's word (World::plan_powered): the body wrench stays as it is up to this step
    // (exclusive); -1: not known, no powered stretch starts.
    std::int64_t steady_until = -1;
    mutable Vec3 com_cache = Vec3::Zero();  // com_now inside a powered stretch, at step com_cache_step
    mutable std::int64_t com_cache_step = -1;
    Mat3 rotation = Mat3::Identity();     // body → global of the state last read
    Vec3 prev_com_velocity = Vec3::Zero();
    Vec3 prev_rate = Vec3::Zero();
    BodyState state;
    static constexpr std::int64_t kMaxQuiet = World::kMaxQuietSteps;
    // The stretch in progress (World::step), quiet or powered (span.powered): world steps
    // [quiet_from, quiet_to] of quiet_dt; meanwhile `free` holds the state read from the span at
    // the current step.
    bool quiet = false;
    QuietSpan span;
    std::int64_t quiet_from = 0, quiet_to = 0;
    double quiet_dt = 0.0;
    bool end_rates_current = false;  // span.end_rates are the rates of `free` (a stretch just ended)
    bool quiet_allowed = true;
    std::int64_t quiet_end_by = 0;
    bool stepped_quietly = false;
    // Inside a stretch the state is read from the span only when asked for (World::state): `stale`
    // says `state` (and `free`, `rotation`) are not yet those of the current step.
    bool stale = false;
    bool has_quiet = false;  // `quiet_done` holds stretches not yet taken
    QuietStretch quiet_done;
  };

  const Testbed& testbed;
  bool lab = false;
  Vec3 gravity = Vec3::Zero();
  Vec3 offset = Vec3::Zero();  // global = ODE + offset (the lab plane is ODE's z = 0)
  dWorldID world = nullptr;
  dJointGroupID contact_group = nullptr;
  std::vector<dGeomID> walls;        // planes of the volume (zero-g) or the table edges (lab)
  std::vector<Vec4> wall_planes;     // n·p = d in global coordinates, n pointing into the volume
  std::vector<Sphere> spheres;
  std::uint64_t contacts = 0;
  std::int64_t steps = 0;
  std::thread::id stepping_thread;

  explicit Impl(const Testbed& tb) : testbed(tb) {}

  // A stretch's share of the IMU's integrals, kept until the plant takes it.
  void add_quiet(Sphere& s, const QuietSpan& span, std::int64_t n) {
    QuietStretch& d = s.quiet_done;
    if (!s.has_quiet) d = QuietStretch{};
    d.steps += static_cast<int>(n);
    d.seconds += span.length;
    d.rate_integral += span.rate_integral();
    d.rate_outer_integral += span.rate_outer_integral();
    d.rate_change += span.end.omega_body - span.start.omega_body;
    const Eigen::Quaterniond& q = span.end.q;
    d.end_attitude = normalized(Quaternion(q.x(), q.y(), q.z(), q.w()));  // as read_state
    d.end_rate = span.end.omega_body;
    d.center_of_mass = s.com;
    if (span.powered) d.specific_force_integral += span.length * span.accel_body;
    s.has_quiet = true;
  }

  // The stretch ends at the current step, before its planned end (a force, a contact, a new mass or
  // dt): its state here is integrated from its start, replacing the one read from the span. Every
  // caller but a new wrench then changes the state or the inertia (a hand-over to ODE, a new
  // mass), so the last stretch's end rates are forgotten even when it had already ended: they are
  // the rates of the state and the inertia it ended with. (A new wrench calls this only inside a
  // stretch, which ends with its end rates forgotten anyway.)
  void end_quiet_early(Sphere& s) {
    s.end_rates_current = false;
    if (!s.quiet) return;
    s.quiet = false;
    QuietSpan part;
    part.start = s.span.start;
    part.start_rates = s.span.start_rates;
    part.powered = s.span.powered;
    part.force_body = s.span.force_body;
    part.torque_body = s.span.torque_body;
    part.accel_body = s.span.accel_body;
    part.fly(s.inertia, s.inertia_inv, static_cast<double>(steps - s.quiet_from) * s.quiet_dt);
    add_quiet(s, part, steps - s.quiet_from);
    refresh(s);  // the state read from the span at this step gives this step's accelerations
    s.free = part.end;
    read_state(s);
    s.prev_com_velocity = s.free.velocity;  // the next step's accelerations start from here
    s.prev_rate = s.state.rate;
  }

  // The free body's step inside a stretch, or the first of a new one: a quiet stretch when nothing
  // acts on it, a powered one under a body wrench the plant says stays as it is for two steps or
  // more (plan_powered). False when it must be integrated alone.
  bool step_quietly(Sphere& s, double dt) {
    const bool powered = has_body_wrench(s);
    if (s.quiet && (dt != s.quiet_dt || powered != s.span.powered ||
                    (powered && (s.body_force != s.span.force_body || s.body_torque != s.span.torque_body))))
      end_quiet_early(s);
    if (!s.quiet) {
      if (!s.quiet_allowed || lab || has_global_wrench(s)) return false;
      std::int64_t n = Sphere::kMaxQuiet;
      if (s.quiet_end_by > steps) n = std::min(n, s.quiet_end_by - steps);
      if (powered) n = std::min(n, s.steady_until - steps);
      if (n < 2) return false;
      const bool after_powered = s.span.powered;
      s.span.start = s.free;
      s.span.powered = powered;
      if (powered) {
        s.span.force_body = s.body_force;
        s.span.torque_body = s.body_torque;
        s.span.accel_body = s.body_force / s.mass;
        s.span.start_rates = powered_rates(s.free, s.inertia, s.inertia_inv, s.span.accel_body, s.body_torque);
      } else if (!s.end_rates_current || after_powered) {
        s.span.start_rates = torque_free_rates(s.free, s.inertia, s.inertia_inv);
      } else {
        s.span.start_rates = s.span.end_rates;
      }
      s.span.fly(s.inertia, s.inertia_inv, static_cast<double>(n) * dt);
      s.quiet = true;
      s.com_cache_step = -1;  // a new span
      s.quiet_from = steps;
      s.quiet_to = steps + n;
      s.quiet_dt = dt;
    }
    const std::int64_t next = steps + 1;
    if (next == s.quiet_to) {  // its planned end: the integrated state
      s.quiet = false;
      s.free = s.span.end;
      s.end_rates_current = true;
      add_quiet(s, s.span, s.quiet_to - s.quiet_from);
      // The step's mean accelerations (set after read_state) start from the span's state a step
      // before the end.
      const double before_end = static_cast<double>(next - 1 - s.quiet_from) / static_cast<double>(s.quiet_to - s.quiet_from);
      s.prev_rate = s.span.rate_at(before_end);
      if (s.span.powered) s.prev_com_velocity = s.span.velocity_at(before_end);
    }
    return true;
  }

  double quiet_tau(const Sphere& s, std::int64_t step) const {
    return static_cast<double>(step - s.quiet_from) / static_cast<double>(s.quiet_to - s.quiet_from);
  }

  // The current step's state of a body inside a stretch, read from its span (when asked for).
  void refresh(Sphere& s) {
    if (!s.stale) return;
    s.stale = false;
    s.free = s.span.at(quiet_tau(s, steps));
    read_state(s);
    if (s.span.powered)  // as a step's: the mean over the step that led here
      s.state.com_acceleration = (s.free.velocity - s.span.velocity_at(quiet_tau(s, steps - 1))) / s.quiet_dt;
    else
      s.state.com_acceleration.setZero();  // no force inside a quiet stretch
    s.state.angular_acceleration = (s.state.rate - s.span.rate_at(quiet_tau(s, steps - 1))) / s.quiet_dt;
  }

  // Contact windows: how long a free body (its centre of mass moving from its velocity with at
  // most the acceleration its window assumed, its centre within |com| of it) stays clear of the
  // walls, and a pair of them of each other, so that the contact tests need not run every step.
  // pair_clear_until[i·n + j] (i < j), pair_accel the relative acceleration the pair's assumed.
  std::vector<std::int64_t> pair_clear_until;
  std::vector<double> pair_accel;

  double window_dt = 0.0;  // the step the windows count in (a different dt forgets them all)

  // The centre of mass now, of a free body (inside a stretch: from its span, exactly as a state
  // read from it would have it).
  Vec3 com_now(const Sphere& s) const {
    if (!s.stale) return s.free.position + offset;
    if (s.span.powered) {  // asked for by every contact test of the step: interpolated once
      if (s.com_cache_step != steps) {
        s.com_cache = s.span.position_at(quiet_tau(s, steps)) + offset;
        s.com_cache_step = steps;
      }
      return s.com_cache;
    }
    return s.span.start.position + (static_cast<double>(steps - s.quiet_from) * s.quiet_dt) * s.span.start.velocity + offset;
  }
  std::size_t pair_stride = 0;  // the number of spheres the world is built for
  std::int64_t& pair_window(std::size_t i, std::size_t j) { return pair_clear_until[std::min(i, j) * pair_stride + std::max(i, j)]; }
  double& pair_window_accel(std::size_t i, std::size_t j) { return pair_accel[std::min(i, j) * pair_stride + std::max(i, j)]; }
  void forget_windows(Sphere& s) {
    s.clear_until = -1;
    const auto i = static_cast<std::size_t>(&s - spheres.data());
    for (std::size_t j = 0; j < spheres.size(); ++j)
      if (j != i) pair_window(i, j) = -1;
  }
  // Steps from now for which a distance `gap` [m] closing at `speed` [m/s] and at most `accel`
  // [m/s²] more stays positive, less one for rounding; 0 when it may not. With accel > 0 the gap
  // gap − speed t − ½ accel t² lasts to its root t* = 2 gap / (speed + √(speed² + 2 accel gap))
  // (the form without cancellation for speed ≥ 0; for a receding pair, (√(…) − speed) / accel).
  static std::int64_t steps_clear(double gap, double speed, double accel, double dt) {
    if (gap <= 0.0) return 0;
    double t;
    if (accel > 0.0) {
      const double root = std::sqrt(speed * speed + 2.0 * accel * gap);
      t = speed >= 0.0 ? 2.0 * gap / (speed + root) : (root - speed) / accel;
    } else {
      if (speed <= 0.0) return std::int64_t{1} << 40;
      t = gap / speed;
    }
    return std::max<std::int64_t>(0, static_cast<std::int64_t>(std::min(t / dt, 1e12)) - 1);
  }
  // The centre of mass's velocity now (a powered stretch's `free` is its start's, not the step's).
  Vec3 com_velocity_now(const Sphere& s) const {
    if (!s.stale || !s.span.powered) return s.free.velocity;  // (quiet: constant)
    return s.span.velocity_at(quiet_tau(s, steps));
  }
  // What ODE's accumulators left on a body just taken back: a global wrench, which no window
  // assumes (the windows are forgotten and none opens while one acts).
  static bool has_global_wrench(const Sphere& s) { return s.force.squaredNorm() > 0.0 || s.torque.squaredNorm() > 0.0; }
  static bool has_body_wrench(const Sphere& s) {
    return s.body_force.squaredNorm() > 0.0 || s.body_torque.squaredNorm() > 0.0;
  }
  // The centre of mass's acceleration in this step is |F|/m for the body-fixed force F, in any
  // attitude; the torque only turns the shell about it (within |com|, which every window keeps).
  static double accel_bound(const Sphere& s) { return s.body_force.norm() / s.mass; }
  // At the start of a step: the windows whose assumption this step's wrench breaks are forgotten.
  void check_windows(std::size_t i) {
    Sphere& s = spheres[i];
    if (has_global_wrench(s)) return forget_windows(s);
    const double a = accel_bound(s);
    if (a > s.wall_accel) s.clear_until = -1;
    for (std::size_t j = i + 1; j < spheres.size(); ++j)  // (a pair with j < i: checked as i's turn came)
      if (a + accel_bound(spheres[j]) > pair_window_accel(i, j)) pair_window(i, j) = -1;
  }
  void open_wall_window(Sphere& s, double dt) {
    if (has_global_wrench(s)) return;
    const Vec3 c = com_now(s), v = com_velocity_now(s);
    const double keep = s.radius + kContactMargin + s.com.norm();
    s.wall_accel = accel_bound(s);
    std::int64_t n = std::int64_t{1} << 40;
    for (const Vec4& pl : wall_planes)
      n = std::min(n, steps_clear(pl.head<3>().dot(c) - pl[3] - keep, -pl.head<3>().dot(v), s.wall_accel, dt));
    s.clear_until = steps + n;
  }
  void open_pair_window(std::size_t i, std::size_t j, double dt) {
    const Sphere &a = spheres[i], &b = spheres[j];
    if (has_global_wrench(a) || has_global_wrench(b)) return;
    const double keep = a.radius + b.radius + kContactMargin + a.com.norm() + b.com.norm();
    const double accel = accel_bound(a) + accel_bound(b);
    pair_window_accel(i, j) = accel;
    pair_window(i, j) = steps + steps_clear((com_now(a) - com_now(b)).norm() - keep,
                                            (com_velocity_now(a) - com_velocity_now(b)).norm(), accel, dt);
  }

  static bool near_wall(const std::vector<Vec4>& planes, const Vec3& c, double radius) {
    for (const Vec4& pl : planes)
      if (pl.head<3>().dot(c) - pl[3] < radius + kContactMargin) return true;
    return false;
  }
  // The contact tests on the current step's geometric centres, reading a stale state only when the
  // test on the centre of mass (widened by |com|) cannot rule a contact out.
  bool near_a_wall(Sphere& s) {
    double slack = 0.0;
    const Vec3 c = centre_for_contacts(s, slack);
    if (!near_wall(wall_planes, c, s.radius + slack)) return false;
    refresh(s);
    return near_wall(wall_planes, s.state.position, s.radius);
  }
  bool near_each_other(Sphere& a, Sphere& b) {
    double slack_a = 0.0, slack_b = 0.0;
    const Vec3 ca = centre_for_contacts(a, slack_a), cb = centre_for_contacts(b, slack_b);
    if ((ca - cb).norm() >= a.radius + b.radius + kContactMargin + slack_a + slack_b) return false;
    refresh(a);
    refresh(b);
    return (a.state.position - b.state.position).norm() < a.radius + b.radius + kContactMargin;
  }

  // The geometric centre for the contact tests without reading a stale state: the centre of mass
  // moves exactly (constant velocity), the centre is within |com| of it.
  Vec3 centre_for_contacts(const Sphere& s, double& slack) const {
    slack = s.stale ? s.com.norm() : 0.0;
    return s.stale ? com_now(s) : s.state.position;
  }

  // The body state (pose, velocities) from wherever it lives, with the frame conversions: ODE's
  // body and `free` hold the centre of mass; BodyState the body origin.
  void read_state(Sphere& s) {
    Vec3 p_com, v_com, w_global;
    if (s.in_ode) {
      s.state.attitude = from_ode(dBodyGetQuaternion(s.body));
      const dReal* R = dBodyGetRotation(s.body);  // body → global, rows of 4 (ODE already has it)
      s.rotation << R[0], R[1], R[2], R[4], R[5], R[6], R[8], R[9], R[10];
      p_com = vec(dBodyGetPosition(s.body)) + offset;
      v_com = vec(dBodyGetLinearVel(s.body));
      w_global = vec(dBodyGetAngularVel(s.body));
      s.state.rate = s.rotation.transpose() * w_global;
    } else {
      const Eigen::Quaterniond& q = s.free.q;
      s.state.attitude = normalized(Quaternion(q.x(), q.y(), q.z(), q.w()));  // as from_ode
      s.rotation = q.toRotationMatrix();
      p_com = s.free.position + offset;
      v_com = s.free.velocity;
      w_global = s.rotation * s.free.omega_body;
      s.state.rate = s.free.omega_body;
    }
    const Vec3 arm = -(s.rotation * s.com);  // centre of mass → body origin, global
    s.state.position = p_com + arm;
    s.state.velocity = v_com + w_global.cross(arm);
    s.state.center_of_mass = s.com;
  }

  // A body changes sides: its state (and this step's force and torque so far) moves with it.
  void hand_to_ode(Sphere& s) {
    if (s.in_ode) return;
    forget_windows(s);
    end_quiet_early(s);  // (and forgets the last stretch's end rates: ODE moves the state on)
    const FreeBody& b = s.free;
    dBodySetPosition(s.body, b.position.x(), b.position.y(), b.position.z());
    dBodySetLinearVel(s.body, b.velocity.x(), b.velocity.y(), b.velocity.z());
    const dQuaternion qn = {b.q.w(), b.q.x(), b.q.y(), b.q.z()};
    dBodySetQuaternion(s.body, qn);
    const Vec3 w_global = b.q * b.omega_body;
    dBodySetAngularVel(s.body, w_global.x(), w_global.y(), w_global.z());
    // This step's wrench so far, turned into the global frame at the step's start, as ODE does.
    const Vec3 f = s.force + s.rotation * s.body_force, t = s.torque + s.rotation * s.body_torque;
    dBodySetForce(s.body, f.x(), f.y(), f.z());
    dBodySetTorque(s.body, t.x(), t.y(), t.z());
    clear_wrench(s);
    dBodyEnable(s.body);
    s.in_ode = true;
  }
  void take_from_ode(Sphere& s) {
    if (!s.in_ode) return;
    FreeBody& b = s.free;
    b.position = vec(dBodyGetPosition(s.body));
    b.velocity = vec(dBodyGetLinearVel(s.body));
    const dReal* q = dBodyGetQuaternion(s.body);
    b.q = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    b.omega_body = b.q.conjugate() * vec(dBodyGetAngularVel(s.body));
    s.force = vec(dBodyGetForce(s.body));
    s.torque = vec(dBodyGetTorque(s.body));
    dBodySetForce(s.body, 0.0, 0.0, 0.0);
    dBodySetTorque(s.body, 0.0, 0.0, 0.0);
    dBodyDisable(s.body);  // ODE's steps leave it alone while it flies free
    s.in_ode = false;
  }

  void clear_wrench(Sphere& s) {
    s.force.setZero();
    s.torque.setZero();
    s.body_force.setZero();
    s.body_torque.setZero();
  }

  // A body that touches nothing this step, in the zero-g volume: stepped outside ODE
  // (free_flight.hpp). The thrusters' wrench turns with the body (powered_flight_step); what ODE's
  // accumulators left (a body just taken back) acts as ODE would have applied it, fixed in the
  // global frame over the step (free_flight_step).
  void fly_free(Sphere& s, double dt) {
    s.stepped_quietly = step_quietly(s, dt);
    if (!s.stepped_quietly) {
      if (has_global_wrench(s))
        free_flight_step(s.free, s.mass, s.inertia, s.inertia_inv, s.force + s.rotation * s.body_force,
                         s.torque + s.rotation * s.body_torque, dt);
      else if (has_body_wrench(s))
        powered_flight_step(s.free, s.inertia, s.inertia_inv, s.body_force / s.mass, s.body_torque, dt);
      else
        free_flight_step(s.free, s.mass, s.inertia, s.inertia_inv, s.force, s.torque, dt);
      s.end_rates_current = false;
    }
    clear_wrench(s);
  }

  void add_contacts(dGeomID a, dGeomID b) {
    dContact c[kMaxContacts];
    const int n = dCollide(a, b, kMaxContacts, &c[0].geom, sizeof(dContact));
    for (int i = 0; i < n; ++i) {
      c[i].surface.mode = dContactBounce | dContactSoftCFM | dContactSoftERP;
      c[i].surface.mu = 0.3;          // plastic shell on aluminium / shell on shell
      c[i].surface.bounce = 0.5;
      c[i].surface.bounce_vel = 0.01;
      c[i].surface.soft_cfm = 1e-5;
      c[i].surface.soft_erp = 0.2;
      dJointID j = dJointCreateContact(world, contact_group, &c[i]);
      dJointAttach(j, dGeomGetBody(c[i].geom.g1), dGeomGetBody(c[i].geom.g2));
      ++contacts;
    }
  }
};

World::World(const Testbed& tb, const std::vector<SphereSetup>& setups) : impl_(std::make_unique<Impl>(tb)) {
  Impl& w = *impl_;
  dInitODE2(0);  // reference counted by ODE; paired with dCloseODE in the destructor
  dAllocateODEDataForThread(dAllocateMaskAll);
  w.stepping_thread = std::this_thread::get_id();
  w.world = dWorldCreate();
  w.contact_group = dJointGroupCreate(0);
  w.lab = tb.gravity == GravityMode::Lab;
  if (w.lab) {
    // The slope of the glass puts a small component of g in the table plane; Plane2D cancels the rest.
    w.gravity = Vec3(-kG * std::sin(tb.table.tilt.x()), -kG * std::sin(tb.table.tilt.y()), -kG);
    w.offset = Vec3(0.0, 0.0, tb.table.center_height);
  }
  dWorldSetGravity(w.world, w.gravity.x(), w.gravity.y(), w.gravity.z());
  dWorldSetStepIslandsProcessingMaxThreadCount(w.world, 1);  // one core: no island job fan-out

  // Walls: the six faces of the volume; on the table only the four edges matter.
  for (int axis = 0; axis < 3; ++axis) {
    if (w.lab && axis == 2) continue;
    for (int side = 0; side < 2; ++side) {
      Vec3 n = Vec3::Zero();
      n[axis] = side == 0 ? 1.0 : -1.0;
      const double bound = side == 0 ? tb.volume_min[axis] : tb.volume_max[axis];
      const double d_global = n[axis] * bound;                // n·p = d on the wall
      const double d_ode = d_global - n.dot(w.offset);
      w.walls.push_back(dCreatePlane(nullptr, n.x(), n.y(), n.z(), d_ode));
      w.wall_planes.emplace_back(n.x(), n.y(), n.z(), d_global);
    }
  }

  w.pair_stride = setups.size();
  w.pair_clear_until.assign(setups.size() * setups.size(), -1);
  w.pair_accel.assign(setups.size() * setups.size(), 0.0);
  w.spheres.reserve(setups.size());  // forget_windows finds a sphere's index from its address
  for (const SphereSetup& s : setups) {
    Impl::Sphere sp;
    sp.body = dBodyCreate(w.world);
    sp.com = s.vehicle.center_of_mass;
    sp.radius = 0.5 * s.vehicle.shell_diameter;
    dBodySetFiniteRotationMode(sp.body, 0);
    dBodySetGyroscopicMode(sp.body, 1);
    dBodySetAutoDisableFlag(sp.body, 0);
    dBodySetDamping(sp.body, 0.0, 0.0);
    const InitialState& init = s.initial;
    dQuaternion q;
    to_ode(init.attitude, q);
    dBodySetQuaternion(sp.body, q);
    const Mat3 theta_t = theta(init.attitude).transpose();
    const Vec3 p_com = init.position + theta_t * sp.com - w.offset;
    dBodySetPosition(sp.body, p_com.x(), p_com.y(), p_com.z());
    const Vec3 w_global = theta_t * init.rate;
    const Vec3 v_com = init.velocity + w_global.cross(theta_t * sp.com);
    dBodySetLinearVel(sp.body, v_com.x(), v_com.y(), v_com.z());
    dBodySetAngularVel(sp.body, w_global.x(), w_global.y(), w_global.z());
    sp.geom = dCreateSphere(nullptr, sp.radius);
    dGeomSetBody(sp.geom, sp.body);
    dGeomSetOffsetPosition(sp.geom, -sp.com.x(), -sp.com.y(), -sp.com.z());  // the shell is centred on the origin
    if (w.lab) {
      dJointID plane = dJointCreatePlane2D(w.world, nullptr);
      dJointAttach(plane, sp.body, nullptr);
    }
    w.spheres.push_back(sp);
    const int i = static_cast<int>(w.spheres.size()) - 1;
    double mass = s.vehicle.mass;
    Mat3 inertia = s.vehicle.inertia;
    if (w.lab) {
      mass += tb.table.carriage_mass;
      inertia(2, 2) += tb.table.carriage_inertia_z;
    }
    set_mass_properties(i, mass, inertia);
    Impl::Sphere& ref = w.spheres.back();
    w.read_state(ref);
    ref.prev_com_velocity = v_com;
    ref.prev_rate = ref.state.rate;
  }
}

World::~World() {
  Impl& w = *impl_;
  for (auto& s : w.spheres) dGeomDestroy(s.geom);
  for (dGeomID g : w.walls) dGeomDestroy(g);
  dJointGroupDestroy(w.contact_group);
  dWorldDestroy(w.world);
  dCloseODE();
}

int World::size() const { return static_cast<int>(impl_->spheres.size()); }
const BodyState& World::state(int i) const {
  Impl::Sphere& s = impl_->spheres[static_cast<std::size_t>(i)];
  impl_->refresh(s);
  return s.state;
}
Vec3 World::gravity() const { return impl_->gravity; }
std::uint64_t World::contacts() const { return impl_->contacts; }

void World::plan_quiet(int i, bool allowed, std::int64_t end_by_step) {
  Impl::Sphere& s = impl_->spheres[static_cast<std::size_t>(i)];
  s.quiet_allowed = allowed;
  s.quiet_end_by = end_by_step;
}

void World::plan_powered(int i, std::int64_t steady_until_step) {
  impl_->spheres[static_cast<std::size_t>(i)].steady_until = steady_until_step;
}

Vec3 World::centre_bound(int i, double& slack) const {
  return impl_->centre_for_contacts(impl_->spheres[static_cast<std::size_t>(i)], slack);
}

bool World::clear_of_walls(int i) const { return impl_->steps < impl_->spheres[static_cast<std::size_t>(i)].clear_until; }

std::int64_t World::untested_steps(double dt) const {
  const Impl& w = *impl_;
  if (w.lab || dt != w.window_dt) return 0;
  std::int64_t n = std::numeric_limits<std::int64_t>::max();
  for (std::size_t i = 0; i < w.spheres.size(); ++i) {
    const Impl::Sphere& s = w.spheres[i];
    if (s.in_ode) return 0;
    // Step j (0-based) tests the walls when steps + j >= clear_until; clear_of_walls() after it
    // holds while steps + j + 1 < clear_until.
    n = std::min(n, s.clear_until - w.steps - 1);
    for (std::size_t j = i + 1; j < w.spheres.size(); ++j)
      n = std::min(n, impl_->pair_clear_until[i * w.pair_stride + j] - w.steps);
  }
  return std::max<std::int64_t>(n, 0);
}

std::int64_t World::coast_steps(double dt, bool wrenches_as_planned) const {
  const Impl& w = *impl_;
  std::int64_t n = untested_steps(dt);
  for (const Impl::Sphere& s : w.spheres) {
    if (!s.quiet || s.quiet_dt != dt || (s.span.powered && !wrenches_as_planned)) return 0;
    n = std::min(n, s.quiet_to - w.steps - 1);  // the step reaching quiet_to ends the stretch: step() it
  }
  return std::max<std::int64_t>(n, 0);
}

// What step(dt) does in such a step: no test, no ODE, every body's step_quietly inside its
// stretch (its state stays stale, read from the span when asked for).
void World::coast(std::int64_t n, double dt, bool wrenches_as_planned) {
  if (n <= 0) return;
  if (n > coast_steps(dt, wrenches_as_planned)) throw std::logic_error("World::coast: more steps than coast_steps()");
  Impl& w = *impl_;
  w.steps += n;
  for (Impl::Sphere& s : w.spheres) {
    s.near_contact = false;
    s.stepped_quietly = true;
    s.stale = true;
    w.clear_wrench(s);
  }
}

bool World::in_quiet_stretch(int i) const { return impl_->spheres[static_cast<std::size_t>(i)].quiet; }

bool World::in_powered_stretch(int i) const {
  const Impl::Sphere& s = impl_->spheres[static_cast<std::size_t>(i)];
  return s.quiet && s.span.powered;
}

bool World::stepped_quietly(int i) const { return impl_->spheres[static_cast<std::size_t>(i)].stepped_quietly; }

bool World::take_quiet(int i, QuietStretch& out) {
  Impl::Sphere& s = impl_->spheres[static_cast<std::size_t>(i)];
  if (!s.has_quiet) return false;
  out = s.quiet_done;
  s.has_quiet = false;
  return true;
}

void World::add_body_force(int i, const Vec3& f, const Vec3& point) { add_body_wrench(i, f, point.cross(f)); }

void World::add_body_wrench(int i, const Vec3& f, const Vec3& moment) {
  Impl::Sphere& s = impl_->spheres[static_cast<std::size_t>(i)];
  const Vec3 torque = moment - s.com.cross(f);  // about the centre of mass, where ODE's body is
  if (s.in_ode) {
    dBodyAddRelForce(s.body, f.x(), f.y(), f.z());
    return dBodyAddRelTorque(s.body, torque.x(), torque.y(), torque.z());
  }
  // Kept in the body frame: the step (fly_free) goes on with a powered stretch of the same wrench,
  // or ends the stretch in progress and integrates it alone. The contact windows that assumed a
  // smaller acceleration are forgotten when the step starts (check_windows).
  s.body_force += f;
  s.body_torque += torque;
}

void World::set_mass_properties(int i, double mass, const Mat3& I, const Vec3& center_of_mass) {
  Impl& w = *impl_;
  Impl::Sphere& s = w.spheres[static_cast<std::size_t>(i)];
  w.end_quiet_early(s);  // the stretch was flown with the old mass
  w.forget_windows(s);
  Vec3 com = center_of_mass;
  if (w.lab) com.z() = s.com.z();  // planar: the attitude is a yaw, body z is vertical (see header)
  const Vec3 shift = com - s.com;  // body frame
  const bool was_free = !s.in_ode;
  if (shift.squaredNorm() > 0.0) {
    w.hand_to_ode(s);  // the shift below works on ODE's body (rare: every 0.1 g of propellant)
    // ODE integrates the body about its position, which must be the centre of mass (ODE's dMass
    // centre is at the body origin). Keeping ODE's body at the centre of mass and offsetting the
    // shell geometry and every force point by it is exact; applying forces about a shifted centre
    // to a body integrated about the old one would not be. So the ODE body moves to the new centre
    // of mass, a material point of the same rigid body: position + R d, velocity + ω × R d.
    const dReal* R = dBodyGetRotation(s.body);
    Mat3 body_to_global;
    body_to_global << R[0], R[1], R[2], R[4], R[5], R[6], R[8], R[9], R[10];
    const Vec3 d = body_to_global * shift;
    const Vec3 p = vec(dBodyGetPosition(s.body)) + d;
    const Vec3 w_global = vec(dBodyGetAngularVel(s.body));
    const Vec3 dv = w_global.cross(d);
    const Vec3 v = vec(dBodyGetLinearVel(s.body)) + dv;
    dBodySetPosition(s.body, p.x(), p.y(), p.z());
    dBodySetLinearVel(s.body, v.x(), v.y(), v.z());
    s.prev_com_velocity += dv;  // the next step's mean acceleration is that of the new point
    s.com = com;
    dGeomSetOffsetPosition(s.geom, -com.x(), -com.y(), -com.z());  // the shell stays centred on the origin
  }
  set_mass_properties(i, mass, I);
  if (was_free) w.take_from_ode(s);
  w.read_state(s);
}

void World::set_mass_properties(int i, double mass, const Mat3& I) {
  Impl::Sphere& s = impl_->spheres[static_cast<std::size_t>(i)];
  impl_->end_quiet_early(s);
  dMass m;
  dMassSetParameters(&m, mass, 0.0, 0.0, 0.0, I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2));
  dBodySetMass(s.body, &m);
  s.mass = mass;
  s.inertia = I;
  s.inertia_inv = I.inverse();
}

void World::step(double dt) {
  Impl& w = *impl_;
  if (std::this_thread::get_id() != w.stepping_thread) {  // ODE keeps per-thread scratch memory
    dAllocateODEDataForThread(dAllocateMaskAll);
    w.stepping_thread = std::this_thread::get_id();
  }
  // Contacts: a cheap distance test first, ODE's collider only for pairs about to touch (after the
  // bodies near one are in ODE, so their geometry is where they are).
  for (Impl::Sphere& s : w.spheres) s.near_contact = w.lab;  // the table's Plane2D and friction are ODE's
  if (dt != w.window_dt) {  // windows count steps of one dt
    for (Impl::Sphere& s : w.spheres) w.forget_windows(s);
    w.window_dt = dt;
  }
  // A free body inside its contact window needs no test (its windows are opened after a test finds
  // it clear, and forgotten when a force beyond what they assumed acts on it or it goes to ODE).
  for (std::size_t i = 0; i < w.spheres.size(); ++i) w.check_windows(i);
  for (std::size_t i = 0; i < w.spheres.size(); ++i) {
    Impl::Sphere& s = w.spheres[i];
    if (w.steps >= s.clear_until) {
      if (w.near_a_wall(s)) s.near_contact = true;
      else if (!s.in_ode) w.open_wall_window(s, dt);  // (on the lab table every body is ODE's)
    }
    for (std::size_t j = i + 1; j < w.spheres.size(); ++j) {
      Impl::Sphere& o = w.spheres[j];
      if (w.steps < w.pair_window(i, j)) continue;
      if (w.near_each_other(s, o)) s.near_contact = o.near_contact = true;
      else if (!s.in_ode && !o.in_ode) w.open_pair_window(i, j, dt);
    }
  }
  bool any_in_ode = false;
  for (Impl::Sphere& s : w.spheres) {
    if (s.near_contact) {
      w.hand_to_ode(s);
      any_in_ode = true;
    } else {
      w.take_from_ode(s);
    }
  }
  for (std::size_t i = 0; i < w.spheres.size(); ++i) {
    Impl::Sphere& s = w.spheres[i];
    if (!s.near_contact) continue;
    for (std::size_t k = 0; k < w.walls.size(); ++k) {
      const Vec4& pl = w.wall_planes[k];
      if (pl.head<3>().dot(s.state.position) - pl[3] < s.radius + kContactMargin) w.add_contacts(s.geom, w.walls[k]);
    }
    for (std::size_t j = i + 1; j < w.spheres.size(); ++j) {
      Impl::Sphere& o = w.spheres[j];
      if (w.near_each_other(s, o)) w.add_contacts(s.geom, o.geom);
    }
    if (w.lab && w.testbed.table.friction > 0.0) {
      // Residual Coulomb friction of the air bearing, smoothed below 1 mm/s so it cannot chatter.
      const Vec3 v = vec(dBodyGetLinearVel(s.body));
      const double speed = std::hypot(v.x(), v.y());
      const double f = w.testbed.table.friction * s.mass * kG / std::max(speed, 1e-3);
      dBodyAddForce(s.body, -f * v.x(), -f * v.y(), 0.0);
    }
  }
  // ODE steps only the bodies that may touch something this step; the others fly free, exactly
  // (free_flight.hpp), disabled in ODE meanwhile so its step leaves them alone.
  for (Impl::Sphere& s : w.spheres) {
    if (!s.in_ode) w.fly_free(s, dt);
    else s.stepped_quietly = false;
  }
  if (any_in_ode) dWorldStep(w.world, dt);
  ++w.steps;
  dJointGroupEmpty(w.contact_group);
  for (Impl::Sphere& s : w.spheres) {
    s.stale = s.quiet;  // inside a stretch: its state is read from the span when asked for
    if (s.stale) continue;
    w.read_state(s);
    const Vec3 v_com = s.in_ode ? vec(dBodyGetLinearVel(s.body)) : s.free.velocity;
    s.state.com_acceleration = (v_com - s.prev_com_velocity) / dt;
    s.state.angular_acceleration = (s.state.rate - s.prev_rate) / dt;
    s.prev_com_velocity = v_com;
    s.prev_rate = s.state.rate;
  }
}

}  // namespace spheres::plant
