#include "spheres/estimation/thesis_steps.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace spheres::estimation {
namespace {

double safe_acos(double x) { return std::acos(std::clamp(x, -1.0, 1.0)); }

int drop_all(RangeSet& ranges, int t, int f) {
  const int n = ranges.count(t, f);
  ranges.drop_face(t, f);
  return n;
}

}  // namespace

void FacePairs::reset() {
  for (auto& row : pair)
    for (auto& p : row) p.valid = false;
}

int FacePairs::count() const {
  int n = 0;
  for (const auto& row : pair)
    for (const auto& p : row) n += p.valid ? 1 : 0;
  return n;
}

int FacePairs::beacons() const {
  int n = 0;
  for (const auto& row : pair) {
    bool any = false;
    for (const auto& p : row) any = any || p.valid;
    n += any ? 1 : 0;
  }
  return n;
}

void epoch_poses(const RangeSet& ranges, const Transmitters& tx, const StateHistory& history, hal::Micros now_us,
                 EpochPoses& out) {
  out.now_us = now_us;
  for (int t = 0; t < kTx; ++t) {
    const hal::Micros at = reception_time_us(ranges, tx, t);
    out.pose[t] = history.at(at);
    out.age[t] = static_cast<double>(now_us - at) * 1e-6;
  }
}

void shift_poses(EpochPoses& poses, const Vec3& dr, const Vec3& dv, const Quaternion& dg) {
  for (int t = 0; t < kTx; ++t) {
    Snapshot& s = poses.pose[t];
    s.position += dr - dv * poses.age[t];
    s.velocity += dv;
    s.attitude = normalized(compose(s.attitude, dg));
  }
}

// --- step 3 -------------------------------------------------------------------------------------

StepCount face_receiver_gate(RangeSet& ranges, int min_receivers) {
  StepCount n;
  for (int t = 0; t < kTx; ++t)
    for (int f = 0; f < kFaces; ++f) {
      const int c = ranges.count(t, f);
      if (c == 0) continue;
      if (c >= min_receivers) {
        n.kept += c;
      } else {
        n.rejected += drop_all(ranges, t, f);
      }
    }
  return n;
}

// --- step 4 -------------------------------------------------------------------------------------

DirectionFit direction_three(double r_a, double r_b, double r_c, double u, double v) {
  DirectionFit fit;
  const double dr_b = r_b - r_a;  // Δr_B ≡ r_B − r_A
  const double dr_c = r_c - r_a;  // Δr_C ≡ r_C − r_A
  const double uv2 = u * u * v * v;
  const double rhs = u * u * dr_c * dr_c + v * v * dr_b * dr_b;
  if (!std::isfinite(uv2) || !std::isfinite(rhs) || !(uv2 > 0.0) || uv2 < rhs) return fit;  // u²v² ≥ u²Δr_C² + v²Δr_B²
  fit.n = Vec3(-dr_b / u,                                   // Eq. 3.18
               -dr_c / v,                                   // Eq. 3.19
               std::sqrt(uv2 - rhs) / std::fabs(u * v));    // Eq. 3.20, the root pointing away from the sphere
  fit.range_at_origin = r_a;
  fit.ok = fit.n.allFinite();
  return fit;
}

DirectionFit direction_least_squares(const double* ranges, const Eigen::Vector2d* uv, int n) {
  DirectionFit fit;
  if (n < 3) return fit;
  // r_k = c − n1 u_k − n2 v_k: rows [1, −u_k, −v_k] of A x = r, x = (c, n1, n2).
  Mat3 AtA = Mat3::Zero();
  Vec3 Atr = Vec3::Zero();
  for (int k = 0; k < n; ++k) {
    const Vec3 a(1.0, -uv[k].x(), -uv[k].y());
    AtA.noalias() += a * a.transpose();
    Atr += a * ranges[k];
  }
  const double det = AtA.determinant();
  if (!std::isfinite(det) || std::fabs(det) < 1e-18) return fit;
  const Vec3 x = AtA.inverse() * Atr;
  double ss = 0.0;
  for (int k = 0; k < n; ++k) {
    const double e = ranges[k] - (x[0] - x[1] * uv[k].x() - x[2] * uv[k].y());
    ss += e * e;
  }
  const double in_plane = x[1] * x[1] + x[2] * x[2];
  if (!x.allFinite() || !(in_plane <= 1.0)) return fit;  // the same existence condition as Eq. 3.20
  fit.n = Vec3(x[1], x[2], std::sqrt(1.0 - in_plane));
  fit.range_at_origin = x[0];
  fit.residual = std::sqrt(ss / n);
  fit.ok = std::isfinite(fit.residual);
  return fit;
}

namespace {

// One plane-wave fit of n receivers (already selected): Eqs. 3.18–3.20 when three form a right
// angle, else the 3×3 solve / least squares. range_at_origin is the range at the face centre.
DirectionFit plane_fit(const std::array<double, kRx>& r, const std::array<Eigen::Vector2d, kRx>& uv, int n) {
  if (n == 3) {
    // Eqs. 3.18–3.20 need A at a right angle: B − A along u only, C − A along v only.
    constexpr double kEps = 1e-9;
    for (int a = 0; a < 3; ++a) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      for (int swap = 0; swap < 2; ++swap) {
        const int ib = swap ? c : b, ic = swap ? b : c;
        const Eigen::Vector2d du = uv[static_cast<std::size_t>(ib)] - uv[static_cast<std::size_t>(a)];
        const Eigen::Vector2d dv = uv[static_cast<std::size_t>(ic)] - uv[static_cast<std::size_t>(a)];
        if (std::fabs(du.y()) < kEps && std::fabs(dv.x()) < kEps && std::fabs(du.x()) > kEps && std::fabs(dv.y()) > kEps) {
          DirectionFit fit = direction_three(r[static_cast<std::size_t>(a)], r[static_cast<std::size_t>(ib)],
                                             r[static_cast<std::size_t>(ic)], du.x(), dv.y());
          if (!fit.ok) return fit;
          // Range at the face centre from the plane wave through A (Eq. 3.16).
          const Eigen::Vector2d& pa = uv[static_cast<std::size_t>(a)];
          fit.range_at_origin = r[static_cast<std::size_t>(a)] + fit.n.x() * pa.x() + fit.n.y() * pa.y();
          return fit;
        }
      }
    }
  }
  return direction_least_squares(r.data(), uv.data(), n);
}

}  // namespace

DirectionFit face_direction(const ReceiverFace& face, const std::array<double, kRx>& ranges, std::uint8_t mask,
                            double max_residual) {
  std::array<double, kRx> r{};
  std::array<Eigen::Vector2d, kRx> uv;
  int n = 0;
  const int available = std::min<int>(kRx, static_cast<int>(face.receivers_uv.size()));
  for (int k = 0; k < available; ++k) {
    if (((mask >> k) & 1U) == 0) continue;
    r[static_cast<std::size_t>(n)] = ranges[static_cast<std::size_t>(k)];
    uv[static_cast<std::size_t>(n)] = face.receivers_uv[static_cast<std::size_t>(k)];
    ++n;
  }
  if (n < 3) return DirectionFit{};
  DirectionFit fit = plane_fit(r, uv, n);
  if (!fit.ok || !(fit.range_at_origin > 0.0)) return DirectionFit{};
  // The wavefront is a sphere of radius ρ about the beacon, not a plane: receiver k at p_k (face
  // plane, from its centre) is farther than the plane wave says by e_k = (|p_k|² − (nᵀp_k)²)/(2ρ),
  // about 0.5 mm at 1 m here. One pass with the ranges corrected by e_k removes it from the
  // direction (a lopsided triple would tilt ~0.5°) and from the centre range (which step 7 uses).
  std::array<double, kRx> rc = r;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d& p = uv[static_cast<std::size_t>(k)];
    const double along = fit.n.x() * p.x() + fit.n.y() * p.y();
    rc[static_cast<std::size_t>(k)] -= (p.squaredNorm() - along * along) / (2.0 * fit.range_at_origin);
  }
  const DirectionFit refined = plane_fit(rc, uv, n);
  if (refined.ok) fit = refined;
  if (n > 3 && !(fit.residual <= max_residual)) fit.ok = false;  // four receivers: an echo breaks the plane
  return fit;
}

StepCount body_direction_vectors(RangeSet& ranges, const VehicleModel& v, double max_residual, FacePairs& pairs) {
  StepCount n;
  const int faces = face_count(v);
  for (int t = 0; t < kTx; ++t)
    for (int f = 0; f < kFaces; ++f) {
      FacePair& p = pairs.pair[t][f];
      p.valid = false;
      const int c = ranges.count(t, f);
      if (c == 0) continue;
      if (f >= faces) {
        n.rejected += drop_all(ranges, t, f);
        continue;
      }
      const ReceiverFace& face = v.faces[static_cast<std::size_t>(f)];
      const DirectionFit fit = face_direction(face, ranges.range[t][f], ranges.mask[t][f], max_residual);
      if (!fit.ok) {
        n.rejected += drop_all(ranges, t, f);
        continue;
      }
      p.valid = true;
      p.n = fit.n;
      p.mu = face.gamma * fit.n;  // μ_ij = Γ_i n_ij
      p.center_range = fit.range_at_origin;
      p.residual = fit.residual;
      p.phi = safe_acos(fit.n.z());
      n.kept += c;
    }
  return n;
}

// --- step 5 -------------------------------------------------------------------------------------

StepCount receiver_angle_gate(RangeSet& ranges, FacePairs& pairs, double max_phi) {
  StepCount n;
  for (int t = 0; t < kTx; ++t)
    for (int f = 0; f < kFaces; ++f) {
      FacePair& p = pairs.pair[t][f];
      if (!p.valid) continue;
      p.phi = safe_acos(p.n.z());  // Eq. 3.23–3.24: φ = arccos(pᵀn) = arccos(n_w)
      if (p.phi <= max_phi) {
        n.kept += ranges.count(t, f);
      } else {
        p.valid = false;
        n.rejected += drop_all(ranges, t, f);
      }
    }
  return n;
}

// --- step 6 -------------------------------------------------------------------------------------

StepCount expected_range_gate(RangeSet& ranges, FacePairs& pairs, const VehicleModel& v, const Transmitters& tx,
                              const EpochPoses& poses, double tolerance, int min_receivers, double max_residual) {
  StepCount n;
  for (int t = 0; t < kTx; ++t) {
    if (!tx.known[static_cast<std::size_t>(t)]) continue;
    const Snapshot& pose = poses.pose[t];
    for (int f = 0; f < kFaces; ++f) {
      FacePair& p = pairs.pair[t][f];
      if (!p.valid) continue;
      bool changed = false;
      for (int r = 0; r < receivers_on(v, f); ++r) {
        if (!ranges.has(t, f, r)) continue;
        const double expected = expected_range(pose.position, pose.attitude, receiver_body(v, f, r), tx.position[t]);
        if (std::fabs(ranges.range[t][f][r] - expected) <= tolerance) {
          ++n.kept;
        } else {
          ranges.drop(t, f, r);
          ++n.rejected;
          changed = true;
        }
      }
      if (!changed) continue;
      const int left = ranges.count(t, f);
      const ReceiverFace& face = v.faces[static_cast<std::size_t>(f)];
      const DirectionFit fit = left >= min_receivers ? face_direction(face, ranges.range[t][f], ranges.mask[t][f], max_residual)
                                                     : DirectionFit{};
      if (!fit.ok) {
        p.valid = false;
        n.kept -= left;
        n.rejected += drop_all(ranges, t, f);
        continue;
      }
      p.n = fit.n;
      p.mu = face.gamma * fit.n;
      p.center_range = fit.range_at_origin;
      p.residual = fit.residual;
      p.phi = safe_acos(fit.n.z());
    }
  }
  return n;
}

// --- step 7 -------------------------------------------------------------------------------------

RoughPosition rough_position(const FacePairs& pairs, const VehicleModel& v, const Transmitters& tx,
                             const EpochPoses& poses, const Vec3& velocity, const Vec3& prior) {
  RoughPosition out;
  std::array<Vec3, kTx> beacon;
  std::array<double, kTx> dist{};
  int nb = 0;
  for (int t = 0; t < kTx; ++t) {
    if (!tx.known[static_cast<std::size_t>(t)]) continue;
    double sum = 0.0;
    int faces = 0;
    for (int f = 0; f < kFaces && f < face_count(v); ++f) {
      const FacePair& p = pairs.pair[t][f];
      if (!p.valid) continue;
      // s_i + ρ_ij μ_ij: sphere centre → beacon in the body frame; its length needs no attitude.
      const double d = (v.faces[static_cast<std::size_t>(f)].center + p.center_range * p.mu).norm();
      if (!std::isfinite(d)) continue;
      sum += d;
      ++faces;
    }
    if (faces == 0) continue;
    // The position at `now`: the beacon seen from r(now) = r(t_j) + v·age.
    const Vec3 vel = velocity.allFinite() ? velocity : Vec3::Zero();
    beacon[static_cast<std::size_t>(nb)] = tx.position[t] + vel * poses.age[t];
    dist[static_cast<std::size_t>(nb)] = sum / faces;
    ++nb;
  }
  out.beacons = nb;
  if (nb < 3) return out;

  Vec3 r = prior.allFinite() ? prior : Vec3::Zero();
  if (nb >= 4) {
    // |t_j − r|² = D_j²; subtracting the mean equation leaves 2 (t_j − t̄)ᵀ r = b_j (linear).
    Vec3 tbar = Vec3::Zero();
    double cbar = 0.0;
    for (int j = 0; j < nb; ++j) {
      tbar += beacon[static_cast<std::size_t>(j)];
      cbar += beacon[static_cast<std::size_t>(j)].squaredNorm() - dist[static_cast<std::size_t>(j)] * dist[static_cast<std::size_t>(j)];
    }
    tbar /= nb;
    cbar /= nb;
    Mat3 AtA = Mat3::Zero();
    Vec3 Atb = Vec3::Zero();
    for (int j = 0; j < nb; ++j) {
      const Vec3 a = 2.0 * (beacon[static_cast<std::size_t>(j)] - tbar);
      const double b = beacon[static_cast<std::size_t>(j)].squaredNorm() -
                       dist[static_cast<std::size_t>(j)] * dist[static_cast<std::size_t>(j)] - cbar;
      AtA.noalias() += a * a.transpose();
      Atb += a * b;
    }
    Eigen::SelfAdjointEigenSolver<Mat3> eig(AtA);
    const Vec3 ev = eig.eigenvalues();
    if (eig.info() == Eigen::Success && ev[0] > 1e-6 * ev[2] && ev[2] > 0.0) {
      const Vec3 lin = eig.eigenvectors() * ((eig.eigenvectors().transpose() * Atb).cwiseQuotient(ev));
      if (lin.allFinite()) r = lin;
    }
  }
  // Gauss–Newton (lightly damped) on Σ (|t_j − r| − D_j)².
  for (int it = 0; it < 20; ++it) {
    Mat3 JtJ = Mat3::Zero();
    Vec3 Jte = Vec3::Zero();
    for (int j = 0; j < nb; ++j) {
      const Vec3 d = r - beacon[static_cast<std::size_t>(j)];
      const double len = d.norm();
      if (!(len > 1e-9)) continue;
      const Vec3 g = d / len;
      const double e = len - dist[static_cast<std::size_t>(j)];
      JtJ.noalias() += g * g.transpose();
      Jte += g * e;
    }
    JtJ += (1e-9 + 1e-6 * JtJ.trace()) * Mat3::Identity();
    const Vec3 step = -JtJ.ldlt().solve(Jte);
    if (!step.allFinite()) return out;
    r += step;
    if (step.norm() < 1e-10) break;
  }
  double ss = 0.0;
  for (int j = 0; j < nb; ++j) {
    const double e = (r - beacon[static_cast<std::size_t>(j)]).norm() - dist[static_cast<std::size_t>(j)];
    ss += e * e;
  }
  out.r = r;
  out.rms = std::sqrt(ss / nb);
  out.ok = r.allFinite() && std::isfinite(out.rms) && out.rms < 0.1;
  return out;
}

bool jump_check(const Vec3& previous, const Vec3& current, double dt, double tolerance, double max_speed) {
  const double allowed = tolerance + max_speed * std::max(0.0, dt);
  const double moved = (current - previous).norm();
  return std::isfinite(moved) && moved <= allowed;
}

// --- step 8 -------------------------------------------------------------------------------------

void global_vectors(FacePairs& pairs, const VehicleModel& v, const Transmitters& tx, const EpochPoses& poses,
                    const Vec3& rough_r, const Vec3& velocity, const Quaternion& dg) {
  for (int t = 0; t < kTx; ++t) {
    const Vec3 r_t = rough_r - velocity * poses.age[t];
    const Mat3 body_to_global = theta(normalized(compose(poses.pose[t].attitude, dg))).transpose();
    for (int f = 0; f < kFaces; ++f) {
      FacePair& p = pairs.pair[t][f];
      if (!p.valid) continue;
      if (!tx.known[static_cast<std::size_t>(t)] || f >= face_count(v)) {
        p.valid = false;
        continue;
      }
      p.v = tx.position[t] - r_t - body_to_global * v.faces[static_cast<std::size_t>(f)].center;  // Eq. 3.21
      p.distance = p.v.norm();
      if (!(p.distance > 1e-6) || !std::isfinite(p.distance)) {
        p.valid = false;
        continue;
      }
      p.nu = p.v / p.distance;  // Eq. 3.22
    }
  }
}

// --- step 9 -------------------------------------------------------------------------------------

StepCount transmitter_angle_gate(RangeSet& ranges, FacePairs& pairs, const Transmitters& tx, double max_psi) {
  StepCount n;
  for (int t = 0; t < kTx; ++t)
    for (int f = 0; f < kFaces; ++f) {
      FacePair& p = pairs.pair[t][f];
      if (!p.valid) {
        if (ranges.count(t, f) > 0) n.rejected += drop_all(ranges, t, f);
        continue;
      }
      p.psi = safe_acos(-p.nu.dot(tx.pointing[t]));  // Eq. 3.25
      if (p.psi < max_psi) {
        n.kept += ranges.count(t, f);
      } else {
        p.valid = false;
        n.rejected += drop_all(ranges, t, f);
      }
    }
  return n;
}

// --- step 10 ------------------------------------------------------------------------------------

QMethodResult pair_attitude(const FacePairs& pairs, const EpochPoses& poses, const Quaternion& q_now,
                            double gap_tolerance) {
  std::array<Vec3, kTx * kFaces> mu, nu;
  int n = 0;
  const Mat3 theta_now = theta(q_now);
  for (int t = 0; t < kTx; ++t) {
    // Θ(q_now) Θ(q_t)ᵀ: the body rotation between the reception and now, from the gyros.
    const Mat3 to_now = theta_now * theta(poses.pose[t].attitude).transpose();
    for (int f = 0; f < kFaces; ++f) {
      const FacePair& p = pairs.pair[t][f];
      if (!p.valid) continue;
      mu[static_cast<std::size_t>(n)] = to_now * p.mu;
      nu[static_cast<std::size_t>(n)] = p.nu;
      ++n;
    }
  }
  return q_method(mu.data(), nu.data(), nullptr, n, gap_tolerance);
}

// --- step 11 ------------------------------------------------------------------------------------

void bias_correction(RangeSet& ranges, const FacePairs& pairs, const BiasTable& table) {
  if (table.empty()) return;
  for (int t = 0; t < kTx; ++t)
    for (int f = 0; f < kFaces; ++f) {
      const FacePair& p = pairs.pair[t][f];
      if (!p.valid) continue;
      const double b = table(p.phi, p.psi, p.distance);
      for (int r = 0; r < kRx; ++r)
        if (ranges.has(t, f, r)) ranges.range[t][f][r] -= b;
    }
}

// --- step 12 ------------------------------------------------------------------------------------

void order_measurements(const RangeSet& ranges, const FacePairs& pairs, MeasurementList& out) {
  out.size = 0;
  for (int t = 0; t < kTx; ++t)          // by beacon,
    for (int f = 0; f < kFaces; ++f) {   // then by face,
      if (!pairs.pair[t][f].valid) continue;
      for (int r = 0; r < kRx; ++r) {    // then by receiver (3.4.3)
        if (!ranges.has(t, f, r) || out.size >= kMaxRanges) continue;
        RangeMeasurement& m = out.m[static_cast<std::size_t>(out.size++)];
        m.tx = static_cast<std::int8_t>(t);
        m.face = static_cast<std::int8_t>(f);
        m.rx = static_cast<std::int8_t>(r);
        m.z = ranges.range[t][f][r];
      }
    }
}

Vec3 range_gradient(const Vec3& r, const Quaternion& q, const Vec3& sigma, const Vec3& t) {
  // Eqs. 3.62–3.64: [Θᵀ(q) σ − t + r] / √ξ, with ξ (Eq. 3.65) the squared norm of that bracket.
  const Vec3 bracket = theta(q).transpose() * sigma - t + r;
  const double root_xi = bracket.norm();
  if (!(root_xi > 0.0)) return Vec3::Zero();
  return bracket / root_xi;
}

bool ekf_position_update(Vec6& x, Mat6& P, const MeasurementList& meas, const VehicleModel& v, const Transmitters& tx,
                         const EpochPoses& poses, double range_variance) {
  const int M = meas.size;
  // R = r·I (Eq. 3.70) must be positive definite; then so is S = H P Hᵀ + R for any P ≥ 0.
  if (M <= 0 || !(range_variance > 0.0) || !std::isfinite(range_variance)) return false;
  // Only the position columns of H are nonzero (Eqs. 3.66–3.68). With H₃ those M×3 columns and
  // P₃ = P(0:3, 0:3), the push-through identity H₃ᵀ (H₃ P₃ H₃ᵀ + r I)⁻¹ = (N P₃ + r I)⁻¹ H₃ᵀ,
  // N = H₃ᵀ H₃, turns the M×M inverse of Eq. 3.37 (M up to 192) into a 3×3 one:
  //   K = P(:, 0:3) A⁻¹ H₃ᵀ with A = N P₃ + r I, so
  //   x⁺ = x + P(:, 0:3) A⁻¹ H₃ᵀ y                  (Eq. 3.38)
  //   P⁺ = P − P(:, 0:3) A⁻¹ N P(0:3, :)            (Eq. 3.39)
  // The same update in exact arithmetic, for 3·3 numbers per measurement instead of an M×M
  // Cholesky factorisation (tests/estimation/test_thesis_steps.cpp checks it against the dense form).
  // A's eigenvalues are those of P₃^½ N P₃^½ + r I, all ≥ r: it is never singular.
  Mat3 N = Mat3::Zero();
  Vec3 b = Vec3::Zero();  // H₃ᵀ y
  int theta_tx = -1;
  // Θᵀ(q) of the current transmitter's reception pose (measurements come by beacon). Set before its
  // first use; initialised only because -O3's flow analysis cannot see that.
  Mat3 theta_t = Mat3::Identity();
  for (int m = 0; m < M; ++m) {
    const RangeMeasurement& z = meas.m[static_cast<std::size_t>(m)];
    const Snapshot& pose = poses.pose[z.tx];
    if (z.tx != theta_tx) {
      theta_t = theta(pose.attitude).transpose();
      theta_tx = z.tx;
    }
    // Eqs. 3.59–3.65: the bracket Θᵀσ − t + r; its norm is the expected range, its direction
    // row m of H (Eq. 3.69).
    const Vec3 bracket = theta_t * receiver_body(v, z.face, z.rx) - tx.position[z.tx] + pose.position;
    const double range = bracket.norm();
    const Vec3 h = range > 0.0 ? Vec3(bracket / range) : Vec3::Zero();
    N.noalias() += h * h.transpose();
    b += h * (z.z - range);  // z − h(x̂) (Eq. 3.38)
  }
  const Mat3 A = N * P.topLeftCorner<3, 3>() + range_variance * Mat3::Identity();
  Eigen::Matrix<double, 3, 7> rhs;
  rhs.col(0) = b;
  rhs.rightCols<6>().noalias() = N * P.topRows<3>();
  const Eigen::Matrix<double, 3, 7> X = A.partialPivLu().solve(rhs);
  const Vec6 dx = P.leftCols<3>() * X.col(0);
  const Mat6 Pu = P - P.leftCols<3>() * X.rightCols<6>();
  const Mat6 Pn = 0.5 * (Pu + Pu.transpose());  // into a new matrix: in place, Eigen would alias
  if (!dx.allFinite() || !Pn.allFinite()) return false;
  x += dx;
  P = Pn;
  return true;
}

}  // namespace spheres::estimation
