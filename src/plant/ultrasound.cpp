#include "spheres/plant/ultrasound.hpp"

#include <algorithm>
#include <cmath>

namespace spheres::plant {
namespace {
constexpr double kCos60 = 0.5;
const double kCos45 = std::sqrt(0.5);
double safe_acos(double x) { return std::acos(std::clamp(x, -1.0, 1.0)); }
}  // namespace

double PathGeometry::phi() const { return safe_acos(cos_phi); }
double PathGeometry::psi() const { return safe_acos(cos_psi); }

bool segment_hits(const Vec3& a, const Vec3& b, const Occluder& o) {
  const Vec3 d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((o.center - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (a + t * d - o.center).squaredNorm() < o.radius * o.radius;
}

namespace {
PathGeometry unblocked_path(const Transmitter& tx, const Vec3& receiver, const Vec3& face_normal) {
  PathGeometry g;
  const Vec3 to_tx = tx.position - receiver;
  g.range = to_tx.norm();
  const Vec3 dir = to_tx / std::max(g.range, 1e-12);
  g.cos_phi = face_normal.dot(dir);
  g.cos_psi = -dir.dot(tx.pointing);
  return g;
}
}  // namespace

PathGeometry path_geometry(const Transmitter& tx, const Vec3& receiver, const Vec3& face_normal,
                           const std::vector<Occluder>& occluders) {
  PathGeometry g = unblocked_path(tx, receiver, face_normal);
  for (const Occluder& o : occluders)
    if (segment_hits(receiver, tx.position, o)) g.blocked = true;
  return g;
}

Transmitter sphere_transmitter(const VehicleModel& v, const BodyState& s) {
  const ReceiverFace& f = v.faces[static_cast<std::size_t>(v.transmitter_face)];
  const Mat3 body_to_global = theta(s.attitude).transpose();
  return {s.position + body_to_global * f.center, body_to_global * f.normal()};
}

Ultrasound::Ultrasound(const Testbed& testbed, const UltrasoundModel& model, RandomStream rng)
    : model_(model),
      rng_(rng),
      c_(testbed.speed_of_sound()),
      cos_rx_(std::cos(model.receiver_cone)),
      cos_tx_(std::cos(model.transmitter_cone)) {}

double Ultrasound::bias(const PathGeometry& g) const {
  const UltrasoundModel& m = model_;
  return m.bias_receiver_60deg * (1.0 - g.cos_phi) / (1.0 - kCos60) +
         m.bias_transmitter_45deg * (1.0 - g.cos_psi) / (1.0 - kCos45) + m.bias_per_meter * g.range;
}

ReceiverGeometry receiver_geometry(const VehicleModel& v) {
  ReceiverGeometry g;
  double face_distance = 1e9;
  for (const ReceiverFace& f : v.faces) face_distance = std::min(face_distance, f.center.norm());
  g.own_radius = 0.95 * face_distance;
  for (std::size_t fi = 0; fi < v.faces.size() && fi < hal::kFaces; ++fi) {
    const ReceiverFace& f = v.faces[fi];
    double height = 1e9;
    for (const Vec3& r : f.receivers_body) {
      g.reach = std::max(g.reach, r.norm());
      height = std::min(height, f.normal().dot(r));
    }
    // The margin covers the rounding of the rotated positions (~1e-16 m) many times over.
    g.clear_of_own[fi] = height > g.own_radius + 1e-9;
  }
  return g;
}

void Ultrasound::measure(int tx_index, const Transmitter& tx, const VehicleModel& v, const BodyState& s,
                         const std::vector<Occluder>& occluders, hal::TofFrame& frame) {
  measure(tx_index, tx, v, receiver_geometry(v), s, occluders, frame);
}

void Ultrasound::measure(int tx_index, const Transmitter& tx, const VehicleModel& v, const ReceiverGeometry& rg,
                         const BodyState& s, const std::vector<Occluder>& occluders, hal::TofFrame& frame) {
  const UltrasoundModel& m = model_;
  const auto t = static_cast<std::size_t>(tx_index);
  const double cos_rx = cos_rx_, cos_tx = cos_tx_;

  // Where the sphere is when the pulse reaches it: flight time from the centre → pose, twice.
  // One pose per sphere is enough: the receivers' flight times differ by < 0.1 ms, in which the
  // sphere moves micrometres.
  // A late pulse (timing offset) leaves after the slot: the sphere moves on meanwhile.
  double flight = (tx.position - s.position).norm() / c_;
  double dt = 0.0;
  Vec3 center;
  for (int it = 0; it < 2; ++it) {
    dt = tx.timing_offset + flight;
    center = s.position + s.velocity * dt;
    flight = (tx.position - center).norm() / c_;
  }
  const Mat3 b2g = theta(propagate(s.attitude, s.rate, dt)).transpose();  // at the second pose's time
  const Occluder own{center, rg.own_radius};
  // The other spheres that can block any of these paths: every receiver is within `reach` of the
  // centre, so its path to the transmitter stays within `reach` of the centre's path; a body
  // farther than its radius plus that from the centre's path blocks none of them (with a margin
  // for rounding: a body left out could not have been hit).
  constexpr std::size_t kNearMax = 8;
  std::array<const Occluder*, kNearMax> near{};
  std::size_t near_count = 0;
  const bool cull = occluders.size() <= kNearMax;
  for (const Occluder& o : occluders) {
    if (!cull) break;
    const Occluder widened{o.center, o.radius + rg.reach + 1e-9};
    if (segment_hits(center, tx.position, widened)) near[near_count++] = &o;
  }
  auto blocked = [&](const Vec3& rx) {
    bool hit = false;
    if (cull) {
      for (std::size_t k = 0; k < near_count; ++k) hit = hit || segment_hits(rx, tx.position, *near[k]);
    } else {
      for (const Occluder& o : occluders) hit = hit || segment_hits(rx, tx.position, o);
    }
    return hit;
  };
  for (std::size_t fi = 0; fi < v.faces.size() && fi < hal::kFaces; ++fi) {
    const ReceiverFace& face = v.faces[fi];
    frame.valid[t][fi] = 0;
    const Vec3 normal = b2g * face.normal();
    // Whole face out of the cones (checked at its centre with a margin): skip its receivers.
    const Vec3 to_face = (tx.position - center - b2g * face.center).normalized();
    if (normal.dot(to_face) < cos_rx - 0.05 || -to_face.dot(tx.pointing) < cos_tx - 0.05) continue;
    // A path inside a receiver cone of less than 90° leaves the face outwards: it cannot cross the
    // own body when the face's receivers are all outside it.
    const bool own_possible = !(rg.clear_of_own[fi] && cos_rx > 0.0);
    for (std::size_t ri = 0; ri < face.receivers_body.size() && ri < hal::kReceiversPerFace; ++ri) {
      const Vec3 rx = center + b2g * face.receivers_body[ri];
      const PathGeometry g = unblocked_path(tx, rx, normal);  // the cones first, the bodies after
      if (g.cos_phi < cos_rx || g.cos_psi < cos_tx) continue;
      if (blocked(rx) || (own_possible && segment_hits(rx, tx.position, own))) continue;
      double path = g.range + bias(g) + rng_.normal(m.range_noise);
      if (m.echo_rate > 0.0 && rng_.bernoulli(m.echo_rate)) {
        path += rng_.uniform(m.echo_extra_min, m.echo_extra_max);
        ++echoes_;
      }
      ++receptions_;
      // Measured from the slot: a beacon whose pulse leaves late adds its latency to every time.
      frame.tof[t][fi][ri] = path / c_ + tx.timing_offset;
      frame.valid[t][fi] = static_cast<std::uint8_t>(frame.valid[t][fi] | (1U << ri));
    }
  }
}

}  // namespace spheres::plant
