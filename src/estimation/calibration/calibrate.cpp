// The batch smoother of sphere_calibrate (README.md here): data preparation, the Ceres problem,
// two passes (the second with the bias table re-linearised and echoes dropped), the covariance.
#include "spheres/calibration/calibrate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>


#include "imu_track.hpp"
#include "initial_trajectory.hpp"
#include "residuals.hpp"
#include "spheres/estimation/propagation.hpp"

namespace spheres::calibration {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

constexpr double kMaxTieGap = 0.5;  // [s] flashes farther apart are not tied by the IMU

// The parameters of one sphere's trajectory.
struct Track {
  std::vector<int> flash;                 // survey flash index of each pose
  std::vector<std::array<double, 6>> pv;  // [r v], global
  std::vector<std::array<double, 4>> q;   // scalar last (body → global read as Eigen [x y z w])
  std::array<double, 3> gyro_bias{}, accel_bias{};
};

// φ and ψ of Eqs. 3.23 / 3.25 for an observation at the current parameters, and its range.
double bias_of(const RangeObservation& o, const double* pv, const double* q, const Vec3& beacon, const Vec3& pointing,
               const estimation::BiasTable& table) {
  if (table.empty()) return 0.0;
  const double s[3] = {o.body_point.x(), o.body_point.y(), o.body_point.z()};
  const double n[3] = {o.face_normal.x(), o.face_normal.y(), o.face_normal.z()};
  double rs[3], rn[3];
  rotate(q, s, rs);
  rotate(q, n, rn);
  Vec3 x;
  for (int i = 0; i < 3; ++i) x[i] = pv[i] + pv[3 + i] * o.dt + rs[i] + o.gravity_term[i];
  const Vec3 d = beacon - x;
  const double range = d.norm();
  const Vec3 u = d / range;
  const double phi = std::acos(std::clamp(u.dot(Vec3(rn[0], rn[1], rn[2])), -1.0, 1.0));
  const double psi = std::acos(std::clamp(-u.dot(pointing), -1.0, 1.0));
  return table(phi, psi, range);
}

// RMS of the residuals no larger than `limit` in magnitude.
double rms_within(const std::vector<double>& r, double limit) {
  double sum = 0.0;
  std::size_t n = 0;
  for (double x : r)
    if (std::fabs(x) <= limit) {
      sum += x * x;
      ++n;
    }
  return n ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

class Progress final : public ceres::IterationCallback {
 public:
  Progress(const CalibrationOptions& o, int pass) : opt_(o), pass_(pass) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (opt_.progress) {
      char line[160];
      std::snprintf(line, sizeof line, "pass %d iteration %2d: cost %.6e  |step| %.2e  %.0f ms (total %.2f s)", pass_,
                    s.iteration, s.cost, s.step_norm, 1e3 * s.iteration_time_in_seconds, s.cumulative_time_in_seconds);
      opt_.progress(line);
    }
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const CalibrationOptions& opt_;
  int pass_;
};

}  // namespace

const char* loss_name(Loss l) { return l == Loss::None ? "none" : l == Loss::Huber ? "huber" : "cauchy"; }

CalibrationResult calibrate(const Survey& survey, const CalibrationOptions& opt) {
  const auto t_start = Clock::now();
  CalibrationResult res;
  const Testbed& nominal = survey.nominal;
  if (nominal.beacons.size() != 5) throw std::invalid_argument("the calibration needs the five beacons of Section 3.2.2");

  // ---- scale anchor --------------------------------------------------------------------------
  const std::optional<double> temperature = opt.temperature_c ? opt.temperature_c : survey.air_temperature_c;
  if (!temperature && opt.distances.empty())
    throw std::invalid_argument(
        "the scale is not anchored: the logs carry no air temperature; give --temperature C or --distance A,B,METRES");
  for (const KnownDistance& d : opt.distances)
    if (d.a < 1 || d.a > 5 || d.b < 1 || d.b > 5 || d.a == d.b || !(d.distance > 0.0) || !(d.sigma > 0.0))
      throw std::invalid_argument("a known distance names two different beacons 1..5 and a positive distance and sigma");
  res.anchor_temperature_c = temperature.value_or(nominal.temperature);
  const double c0 = speed_of_sound_at(res.anchor_temperature_c);

  // ---- parameters ----------------------------------------------------------------------------
  std::array<std::array<double, 4>, 5> beacon{};
  std::array<Vec3, 5> nominal_pos;
  for (std::size_t j = 0; j < 5; ++j) {
    nominal_pos[j] = nominal.beacons[j].position;
    for (int i = 0; i < 3; ++i) beacon[j][static_cast<std::size_t>(i)] = nominal_pos[j][i];
    beacon[j][3] = 0.0;
  }
  double c = c0;
  const Vec3 g = estimation::testbed_gravity(nominal);

  // ---- data: poses from the flight's own estimator, receptions with their motion ---------------
  std::vector<Track> tracks(survey.spheres.size());
  std::vector<RangeObservation> obs;
  struct Tie {
    int sphere, a, b;  // pose indices
    Preintegrated pre;      // its split_sigma covers thrusting across the cut samples
    double lever_sigma;  // [m/s] the smoothed ω̇ × p term's noise over the tie
  };
  std::vector<Tie> ties;
  std::array<std::size_t, 5> heard{};
  for (std::size_t si = 0; si < survey.spheres.size(); ++si) {
    const SphereLog& s = survey.spheres[si];
    const ImuTrack imu(s.vehicle, s.imu);
    const std::vector<FlashState> init = initial_trajectory(s, nominal, opt.bias_table);
    Track& tr = tracks[si];
    int previous_pose = -1;
    hal::Micros previous_t = 0;
    for (std::size_t k = 0; k < s.flashes.size(); ++k) {
      if (!init[k].acquired) continue;
      const Flash& f = s.flashes[k];
      const int pose = static_cast<int>(tr.flash.size());
      tr.flash.push_back(static_cast<int>(k));
      const State& st = init[k].state;
      tr.pv.push_back({st.position.x(), st.position.y(), st.position.z(), st.velocity.x(), st.velocity.y(), st.velocity.z()});
      tr.q.push_back({st.attitude.q1(), st.attitude.q2(), st.attitude.q3(), st.attitude.q4()});
      ++res.flashes;
      // One motion per beacon (its receivers hear it within a fraction of a millisecond).
      std::array<double, 5> mean_tof{};
      std::array<int, 5> count{};
      for (const record::Reception& r : f.receptions) {
        mean_tof[r.tx] += r.tof;
        ++count[r.tx];
      }
      std::vector<hal::Micros> times;
      std::vector<int> which;
      for (int j = 0; j < 5; ++j) {
        if (!count[static_cast<std::size_t>(j)]) continue;
        const double dt = nominal.beacons[static_cast<std::size_t>(j)].ping_delay + mean_tof[static_cast<std::size_t>(j)] / count[static_cast<std::size_t>(j)];
        times.push_back(f.t_us + static_cast<hal::Micros>(std::llround(dt * 1e6)));
        which.push_back(j);
      }
      std::vector<Preintegrated> motion;
      imu.integrate(f.t_us, times, motion);
      for (const record::Reception& r : f.receptions) {
        const auto it = std::find(which.begin(), which.end(), static_cast<int>(r.tx));
        const Preintegrated& m = motion[static_cast<std::size_t>(it - which.begin())];
        const ReceiverFace& face = s.vehicle.faces[r.face];
        if (r.rx >= face.receivers_body.size()) continue;
        RangeObservation o;
        o.sphere = static_cast<int>(si);
        o.flash = pose;
        o.beacon = r.tx;
        o.face = r.face;
        o.receiver = r.rx;
        o.tof = r.tof;
        o.dt = m.seconds;
        o.body_point = m.position + m.rotation * face.receivers_body[r.rx];
        o.face_normal = m.rotation * face.normal();
        o.gravity_term = 0.5 * g * m.seconds * m.seconds;
        obs.push_back(o);
        ++heard[r.tx];
      }
      // The IMU tie to the previous pose.
      if (opt.imu && previous_pose >= 0 && 1e-6 * static_cast<double>(f.t_us - previous_t) <= kMaxTieGap) {
        std::vector<Preintegrated> pre;
        imu.integrate(previous_t, {f.t_us}, pre);
        // The lever-arm term integrates to (ω_b − ω_a) × p: two smoothed rates' noise.
        const double rate_sigma = opt.gyro_noise / std::sqrt(imu.period());
        const double lever = std::sqrt(2.0 / static_cast<double>(ImuTrack::kSmooth)) * rate_sigma * imu.lever_arm();
        ties.push_back({static_cast<int>(si), previous_pose, pose, pre.front(), lever});
      }
      previous_pose = pose;
      previous_t = f.t_us;
    }
  }
  res.receptions = obs.size();

  // Beacons nobody heard cannot be placed: say so before solving anything.
  for (int j = 0; j < 5; ++j)
    if (heard[static_cast<std::size_t>(j)] < 30) res.unobservable.push_back(j + 1);
  if (res.flashes < 10 || !res.unobservable.empty()) {
    res.message = res.flashes < 10 ? "the survey has fewer than 10 flashes with a position fix"
                                   : "beacons heard fewer than 30 times cannot be placed";
    if (res.flashes < 10)
      for (int j = 1; j <= 5; ++j)
        if (std::find(res.unobservable.begin(), res.unobservable.end(), j) == res.unobservable.end())
          res.unobservable.push_back(j);
    std::sort(res.unobservable.begin(), res.unobservable.end());
    res.total_seconds = since(t_start);
    return res;
  }

  // Bias table at the starting geometry, and the residuals with the nominal layout.
  auto refresh_bias = [&] {
    for (RangeObservation& o : obs) {
      const Track& tr = tracks[static_cast<std::size_t>(o.sphere)];
      const auto& b = beacon[static_cast<std::size_t>(o.beacon)];
      o.bias = bias_of(o, tr.pv[static_cast<std::size_t>(o.flash)].data(), tr.q[static_cast<std::size_t>(o.flash)].data(),
                       Vec3(b[0], b[1], b[2]), nominal.beacons[static_cast<std::size_t>(o.beacon)].pointing, opt.bias_table);
    }
  };
  auto residual_with = [&](const RangeObservation& o, double speed) {
    const Track& tr = tracks[static_cast<std::size_t>(o.sphere)];
    return RangeCost::metres(o, tr.pv[static_cast<std::size_t>(o.flash)].data(), tr.q[static_cast<std::size_t>(o.flash)].data(),
                             beacon[static_cast<std::size_t>(o.beacon)].data(), speed);
  };
  auto residual_m = [&](const RangeObservation& o) { return residual_with(o, c); };
  refresh_bias();
  // Before: the nominal layout with its own speed of sound, no timing offsets, the flown estimate.
  res.residuals_before.reserve(obs.size());
  for (const RangeObservation& o : obs) res.residuals_before.push_back(residual_with(o, nominal.speed_of_sound()));

  // ---- the problem -----------------------------------------------------------------------------
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::EigenQuaternionManifold quaternion;
  const RobustKind robust = opt.loss == Loss::Huber ? RobustKind::Huber : opt.loss == Loss::Cauchy ? RobustKind::Cauchy
                                                                                                  : RobustKind::None;
  // One residual block per (sphere, flash, beacon): the receptions of one pulse, contiguous in obs.
  std::vector<std::uint8_t> dropped(obs.size(), 0);
  for (std::size_t i = 0; i < obs.size();) {
    std::size_t n = 1;
    while (i + n < obs.size() && obs[i + n].sphere == obs[i].sphere && obs[i + n].flash == obs[i].flash &&
           obs[i + n].beacon == obs[i].beacon)
      ++n;
    const RangeObservation& o = obs[i];
    Track& tr = tracks[static_cast<std::size_t>(o.sphere)];
    problem.AddResidualBlock(new RangeGroupCost(&obs[i], static_cast<int>(n), opt.range_sigma, robust, opt.loss_scale,
                                                &dropped, i),
                             nullptr, tr.pv[static_cast<std::size_t>(o.flash)].data(),
                             tr.q[static_cast<std::size_t>(o.flash)].data(),
                             beacon[static_cast<std::size_t>(o.beacon)].data(), &c);
    i += n;
  }
  for (Track& tr : tracks)
    for (auto& q : tr.q)
      if (problem.HasParameterBlock(q.data())) problem.SetManifold(q.data(), &quaternion);
  for (const Tie& t : ties) {
    Track& tr = tracks[static_cast<std::size_t>(t.sphere)];
    const double dt = t.pre.seconds;
    Eigen::Quaterniond m(t.pre.rotation);
    m.normalize();
    auto* rot = new RotationTie{{m.x(), m.y(), m.z(), m.w()}, dt, 1.0 / (opt.gyro_noise * std::sqrt(dt))};
    for (auto* block : {tr.q[static_cast<std::size_t>(t.a)].data(), tr.q[static_cast<std::size_t>(t.b)].data()})
      if (!problem.HasParameterBlock(block)) {
        problem.AddParameterBlock(block, 4, &quaternion);
      }
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RotationTie, 3, 4, 4, 3>(rot), nullptr,
                             tr.q[static_cast<std::size_t>(t.a)].data(), tr.q[static_cast<std::size_t>(t.b)].data(),
                             tr.gyro_bias.data());
    // Velocity: the random walk, what the motion model misses, and the thrust split at the cuts.
    const double sv = std::sqrt(opt.accel_noise * opt.accel_noise * dt + std::pow(opt.accel_model_sigma * dt, 2) +
                                t.pre.split_sigma * t.pre.split_sigma + t.lever_sigma * t.lever_sigma);
    const double sp = sv * dt / std::sqrt(3.0);
    auto* trn = new TranslationTie{{t.pre.velocity.x(), t.pre.velocity.y(), t.pre.velocity.z()},
                                   {t.pre.position.x(), t.pre.position.y(), t.pre.position.z()},
                                   {g.x(), g.y(), g.z()},
                                   dt,
                                   1.0 / sv,
                                   1.0 / sp};
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<TranslationTie, 6, 6, 6, 4, 3>(trn), nullptr,
                             tr.pv[static_cast<std::size_t>(t.a)].data(), tr.pv[static_cast<std::size_t>(t.b)].data(),
                             tr.q[static_cast<std::size_t>(t.a)].data(), tr.accel_bias.data());
  }
  problem.AddResidualBlock(new GaugeCost(nominal_pos, opt.gauge_sigma), nullptr, beacon[0].data(), beacon[1].data(),
                           beacon[2].data(), beacon[3].data(), beacon[4].data());
  for (std::size_t j = 0; j < 5; ++j) {
    const double ib = 1.0 / opt.beacon_prior_sigma, io = 1.0 / opt.offset_prior_sigma;
    problem.AddResidualBlock(new PriorCost({nominal_pos[j].x(), nominal_pos[j].y(), nominal_pos[j].z(), 0.0}, {ib, ib, ib, io}),
                             nullptr, beacon[j].data());
  }
  // The scale. A measured distance leaves c free; the thermometer alone holds it, at c(T) with
  // temperature_sigma_c = 0 (the default), or as a prior of that 1σ. Held by default because the
  // survey's own scale information (the 0.2 m receiver array, the IMU) is weak and was found to
  // pull the free scale 0.3–0.5 % off on the shipped survey (README: "the scale").
  if (temperature && opt.distances.empty() && opt.temperature_sigma_c <= 0.0) {
    problem.SetParameterBlockConstant(&c);
  } else if (temperature && opt.temperature_sigma_c > 0.0) {
    const double dcdt = 331.3 / (2.0 * 273.15 * std::sqrt(1.0 + *temperature / 273.15));
    problem.AddResidualBlock(new PriorCost({c0}, {1.0 / (dcdt * opt.temperature_sigma_c)}), nullptr, &c);
  }
  for (const KnownDistance& d : opt.distances)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DistanceCost, 1, 4, 4>(new DistanceCost{d.distance, 1.0 / d.sigma}),
                             nullptr, beacon[static_cast<std::size_t>(d.a - 1)].data(), beacon[static_cast<std::size_t>(d.b - 1)].data());
  // Biases get a weak prior too: without thrusting, an accelerometer bias is all but free.
  for (Track& tr : tracks) {
    if (problem.HasParameterBlock(tr.gyro_bias.data()))
      problem.AddResidualBlock(new PriorCost({0, 0, 0}, {100, 100, 100}), nullptr, tr.gyro_bias.data());
    if (problem.HasParameterBlock(tr.accel_bias.data()))
      problem.AddResidualBlock(new PriorCost({0, 0, 0}, {100, 100, 100}), nullptr, tr.accel_bias.data());
  }

  // ---- solve: two passes -----------------------------------------------------------------------
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.num_threads = opt.threads;
  so.max_num_iterations = opt.max_iterations;
  so.function_tolerance = 1e-9;
  so.gradient_tolerance = 1e-12;
  so.parameter_tolerance = 1e-10;
  so.update_state_every_iteration = false;
  const auto solve_start = Clock::now();
  int total_iterations = 0;
  bool converged = true;
  for (int pass = 1; pass <= 2; ++pass) {
    Progress cb(opt, pass);
    so.callbacks = {&cb};
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    PassFigures pf;
    pf.iterations = static_cast<int>(summary.iterations.size()) - 1;
    pf.seconds = summary.total_time_in_seconds;
    pf.initial_cost = summary.initial_cost;
    pf.final_cost = summary.final_cost;
    pf.termination = ceres::TerminationTypeToString(summary.termination_type);
    total_iterations += std::max(pf.iterations, 0);
    res.passes.push_back(pf);
    if (pass == 1) {
      res.residual_blocks = static_cast<std::size_t>(summary.num_residual_blocks);
      res.parameter_blocks = static_cast<std::size_t>(summary.num_parameter_blocks);
      res.parameters = static_cast<std::size_t>(summary.num_effective_parameters);
    }
    converged = summary.termination_type == ceres::CONVERGENCE || summary.termination_type == ceres::NO_CONVERGENCE;
    if (summary.termination_type == ceres::FAILURE) {
      res.message = "the solver failed: " + summary.message;
      converged = false;
      break;
    }
    if (pass == 2) break;
    // Re-linearise step 11's bias at the solved geometry; drop what the first pass calls an echo.
    refresh_bias();
    if (opt.loss != Loss::None && opt.outlier_sigmas > 0.0) {
      for (std::size_t i = 0; i < obs.size(); ++i) {
        if (dropped[i]) continue;
        if (std::fabs(residual_m(obs[i])) > opt.outlier_sigmas * opt.range_sigma) {
          dropped[i] = 1;
          ++res.outliers;
        }
      }
    }
  }
  res.solve_seconds = since(solve_start);
  res.ms_per_iteration = total_iterations ? 1e3 * res.solve_seconds / total_iterations : 0.0;

  // ---- results ---------------------------------------------------------------------------------
  std::vector<double> inliers;
  res.residuals_after.reserve(obs.size());
  std::array<std::size_t, 5> used{};
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const double r = residual_m(obs[i]);
    res.residuals_after.push_back(r);
    if (!dropped[i]) {
      inliers.push_back(r);
      ++used[static_cast<std::size_t>(obs[i].beacon)];
    }
  }
  res.rms_after = rms_within(inliers, 1e300);
  // Before: echoes (0.2–1.5 m late) would swamp the figure; what the nominal layout misses is cm.
  res.rms_before = rms_within(res.residuals_before, opt.outlier_sigmas > 0 ? 0.1 : 1e300);
  res.speed_of_sound = c;
  res.gyro_bias = Vec3(tracks.front().gyro_bias.data());
  res.accel_bias = Vec3(tracks.front().accel_bias.data());
  for (std::size_t j = 0; j < 5; ++j) {
    BeaconResult b;
    b.id = nominal.beacons[j].id;
    b.nominal = nominal_pos[j];
    b.calibrated = Vec3(beacon[j][0], beacon[j][1], beacon[j][2]);
    b.timing_offset = beacon[j][3];
    b.receptions = used[j];
    res.beacons.push_back(b);
  }
  for (std::size_t si = 0; si < tracks.size(); ++si)
    for (std::size_t k = 0; k < tracks[si].flash.size(); ++k) {
      CalibrationResult::Pose p;
      p.sphere = survey.spheres[si].id;
      p.t_us = survey.spheres[si].flashes[static_cast<std::size_t>(tracks[si].flash[k])].t_us;
      p.position = Vec3(tracks[si].pv[k][0], tracks[si].pv[k][1], tracks[si].pv[k][2]);
      p.attitude = Vec4(tracks[si].q[k][0], tracks[si].q[k][1], tracks[si].q[k][2], tracks[si].q[k][3]);
      res.trajectory.push_back(p);
    }

  if (opt.covariance && converged) {
    const auto cov_start = Clock::now();
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = opt.threads;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks;
    for (auto& b : beacon) blocks.emplace_back(b.data(), b.data());
    blocks.emplace_back(&c, &c);
    if (cov.Compute(blocks, &problem)) {
      for (std::size_t j = 0; j < 5; ++j) {
        double m[16];
        cov.GetCovarianceBlock(beacon[j].data(), beacon[j].data(), m);
        BeaconResult& b = res.beacons[j];
        for (int r = 0; r < 3; ++r)
          for (int k = 0; k < 3; ++k) b.covariance(r, k) = 0.5 * (m[r * 4 + k] + m[k * 4 + r]);
        b.timing_offset_sigma = std::sqrt(std::max(0.0, m[15]));
        b.sigma = std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Mat3>(b.covariance).eigenvalues().maxCoeff()));
        if (b.sigma > opt.unobservable_sigma) {
          b.observable = false;
          res.unobservable.push_back(b.id);
        }
      }
      double cc = 0.0;
      cov.GetCovarianceBlock(&c, &c, &cc);
      res.speed_of_sound_sigma = std::sqrt(std::max(0.0, cc));
    } else {
      res.message = "the covariance could not be computed (the problem is rank deficient)";
      for (int j = 1; j <= 5; ++j) res.unobservable.push_back(j);
    }
    res.covariance_seconds = since(cov_start);
  }
  if (!res.unobservable.empty() && res.message.empty())
    res.message = "the survey does not observe these beacons (1-sigma beyond " + std::to_string(opt.unobservable_sigma) + " m)";
  if (!converged && res.message.empty()) res.message = "the solver did not converge";
  res.ok = converged && res.unobservable.empty() && res.message.empty();
  res.total_seconds = since(t_start);
  return res;
}

}  // namespace spheres::calibration
