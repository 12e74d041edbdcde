#include "spheres/estimation/memoryless.hpp"

namespace spheres::estimation {

MemorylessSolver::MemorylessSolver(const LogicConfig& config, const VehicleModel& vehicle, const Testbed& testbed)
    : config_(config),
      vehicle_(vehicle),
      tx_(Transmitters::from_testbed(testbed)),
      speed_of_sound_(testbed.speed_of_sound()) {}

const MemorylessSolver::Result& MemorylessSolver::run(const hal::TofFrame& frame, const StateHistory& history,
                                                      bool acquired, bool iterate_attitude) {
  result_ = Result{};
  Result& res = result_;
  const LogicConfig& c = config_;
  // 1. times of flight → ranges (the wall beacons; the reference ranged nothing else).
  const StepCount s1 = tof_to_ranges(frame, speed_of_sound_, tx_, ranges_, 0, hal::kBeacons - 1);
  res.received = s1.kept + s1.rejected;
  auto finish = [&]() -> const Result& {
    res.rejected = res.received - ranges_.count();
    return res;
  };
  // 2. range gate; 3. faces with enough receivers.
  range_gate(ranges_, c.range_min, c.range_max);
  face_receiver_gate(ranges_, c.min_receivers);
  // 4. body-frame direction vectors; 5. receiver angle.
  pairs_.reset();
  body_direction_vectors(ranges_, vehicle_, c.max_direction_residual, pairs_);
  receiver_angle_gate(ranges_, pairs_, c.max_receiver_angle);
  const Snapshot now = history.newest();
  epoch_poses(ranges_, tx_, history, now.t_us, poses_);
  // 6. expected-range gate (needs a trusted estimate).
  if (acquired)
    expected_range_gate(ranges_, pairs_, vehicle_, tx_, poses_, c.expected_range_tolerance, c.min_receivers,
                        c.max_direction_residual);
  // 7. rough memoryless position, jump check against the previous one.
  res.rough = rough_position(pairs_, vehicle_, tx_, poses_, now.velocity, now.position);
  if (!res.rough.ok) {
    for (auto& row : ranges_.mask) row.fill(0);
    pairs_.reset();
    return finish();
  }
  if (acquired && have_previous_) {
    const double dt = static_cast<double>(now.t_us - previous_t_us_) * 1e-6;
    if (!jump_check(previous_, res.rough.r, dt, c.jump_tolerance, c.max_speed)) {
      if (++aborts_ < c.jump_reset_count) {
        res.jump_rejected = true;
        for (auto& row : ranges_.mask) row.fill(0);
        pairs_.reset();
        return finish();
      }
    }
  }
  aborts_ = 0;
  have_previous_ = true;
  previous_ = res.rough.r;
  previous_t_us_ = now.t_us;

  // 8–10. global vectors, transmitter angle, q-method. Without a trusted attitude, steps 8 and 10
  // are iterated first (Θ̂ᵀ s_i of Eq. 3.21 depends on it; each pass shrinks its error ~10×).
  Quaternion q_now = now.attitude;
  if (!acquired || iterate_attitude) {
    for (int it = 0; it < 3; ++it) {
      global_vectors(pairs_, vehicle_, tx_, poses_, res.rough.r, now.velocity, global_correction(now.attitude, q_now));
      const QMethodResult q = pair_attitude(pairs_, poses_, now.attitude, c.eigenvalue_gap);
      if (!q.ok) break;
      q_now = q.q;
    }
  }
  global_vectors(pairs_, vehicle_, tx_, poses_, res.rough.r, now.velocity, global_correction(now.attitude, q_now));
  transmitter_angle_gate(ranges_, pairs_, tx_, c.max_transmitter_angle);
  res.vectors = pairs_.count();
  res.attitude = pair_attitude(pairs_, poses_, now.attitude, c.eigenvalue_gap);
  return finish();
}

}  // namespace spheres::estimation
