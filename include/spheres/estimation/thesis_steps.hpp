// The PADS global-update algorithm path of Section 3.5, one function per step (steps 1–2 are in
// measurements.hpp, step 10 in qmethod.hpp). Quantities follow Table 3.1: face i, beacon j,
// receiver h; n (sensor frame), μ (body), ν (global), φ (Eq. 3.23), ψ (Eq. 3.25).
// All functions work in caller-owned fixed-size buffers and never allocate.
#pragma once

#include <array>

#include "spheres/estimation/bias_table.hpp"
#include "spheres/estimation/measurements.hpp"
#include "spheres/estimation/propagation.hpp"
#include "spheres/estimation/qmethod.hpp"

namespace spheres::estimation {

/// What the logic knows about one (beacon j, face i) pair.
struct FacePair {
  bool valid = false;
  Vec3 n = Vec3::Zero();      ///< n_ij, sensor (u, v, w) frame: unit, towards the beacon (Eqs. 3.18–3.20)
  Vec3 mu = Vec3::Zero();     ///< μ_ij = Γ_i n_ij, body frame, at the pair's reception time
  double center_range = 0.0;  ///< range from the face centre (plane-wave fit) [m]
  double residual = 0.0;      ///< rms residual of the plane fit (four receivers) [m]
  double phi = 0.0;           ///< receiver angle (Eq. 3.23–3.24) [rad]
  Vec3 v = Vec3::Zero();      ///< v_ij, face centre → beacon, global (Eq. 3.21)
  double distance = 0.0;      ///< |v_ij| [m]
  Vec3 nu = Vec3::Zero();     ///< ν_ij (Eq. 3.22)
  double psi = 0.0;           ///< transmitter angle (Eq. 3.25) [rad]
};

struct FacePairs {
  std::array<std::array<FacePair, kFaces>, kTx> pair{};
  void reset();
  int count() const;
  int beacons() const;  ///< transmitters with at least one valid pair
};

/// Poses of the sphere when each transmitter's ultrasound arrived (from the propagated history),
/// and how long before the update time `now` that was.
struct EpochPoses {
  hal::Micros now_us = 0;
  std::array<Snapshot, kTx> pose{};
  std::array<double, kTx> age{};  ///< now − reception time [s]
};
void epoch_poses(const RangeSet& ranges, const Transmitters& tx, const StateHistory& history, hal::Micros now_us,
                 EpochPoses& out);
/// Applies a state correction made at now_us (as StateHistory::correct) to the epoch poses.
void shift_poses(EpochPoses& poses, const Vec3& dr, const Vec3& dv, const Quaternion& dg);

/// Step 3: keep the faces that received a transmitter on at least `min_receivers` receivers.
StepCount face_receiver_gate(RangeSet& ranges, int min_receivers);

/// Step 4, Eqs. 3.18–3.20 as printed: receivers A (origin), B at distance u along the sensor u-axis,
/// C at distance v along the v-axis (u, v may be negative: the signed offsets B − A, C − A).
/// ok = false when u²v² < u²Δr_C² + v²Δr_B² (no real n3). center_range is r_A (range at A).
struct DirectionFit {
  bool ok = false;
  Vec3 n = Vec3::Zero();
  double range_at_origin = 0.0;  ///< range at the fit's origin (A for three receivers, the face centre for LS)
  double residual = 0.0;
};
DirectionFit direction_three(double r_a, double r_b, double r_c, double u, double v);

/// Step 4 with more receivers: least squares for (c, n1, n2) in r_k = c − n1 u_k − n2 v_k (the plane
/// wave of Eq. 3.16 through each receiver, c the range at the face centre), then n3 from n1² + n2² ≤ 1
/// (the same existence condition). `uv` are the receivers' positions from the face centre.
DirectionFit direction_least_squares(const double* ranges, const Eigen::Vector2d* uv, int n);

/// Step 4 for one face: three receivers that form a right angle use Eq. 3.18–3.20 directly, any other
/// three a 3×3 solve, four the least squares (rejected when its rms residual exceeds `max_residual`:
/// an echo breaks the plane). The fit is repeated once with each range corrected for the wavefront's
/// curvature, (|p_k|² − (nᵀp_k)²)/(2ρ) (~0.5 mm at 1 m on the flight face). range_at_origin is the
/// range at the face centre.
DirectionFit face_direction(const ReceiverFace& face, const std::array<double, kRx>& ranges, std::uint8_t mask,
                            double max_residual);

/// Step 4 for every face still kept: fills n, μ = Γ n, center_range; drops faces whose fit fails.
StepCount body_direction_vectors(RangeSet& ranges, const VehicleModel& v, double max_residual, FacePairs& pairs);

/// Step 5: receiver angle φ_ij = arccos(n_ij,w) (Eq. 3.23–3.24); keep pairs with φ ≤ max_phi.
StepCount receiver_angle_gate(RangeSet& ranges, FacePairs& pairs, double max_phi);

/// Step 6: keep ranges within `tolerance` of the range expected from the current estimate (Eq. 3.61
/// at each transmitter's reception pose). Pairs that lose receivers are refitted (step 4) or dropped
/// below `min_receivers`.
StepCount expected_range_gate(RangeSet& ranges, FacePairs& pairs, const VehicleModel& v, const Transmitters& tx,
                              const EpochPoses& poses, double tolerance, int min_receivers, double max_residual);

/// Step 7: rough memoryless position from the body vectors and the beacon positions only. For each
/// pair, s_i + ρ_ij μ_ij is the body-frame vector from the sphere centre to beacon j, so its length
/// D_j = |t_j − r| does not depend on the attitude; r follows by multilateration (linear least
/// squares with ≥ 4 beacons, then Gauss–Newton from it or from `prior`). Beacon positions are moved
/// by the estimated velocity × age so that the result is the position at `poses.now_us`.
struct RoughPosition {
  bool ok = false;
  Vec3 r = Vec3::Zero();
  int beacons = 0;
  double rms = 0.0;  ///< rms of |t_j − r| − D_j [m]
};
RoughPosition rough_position(const FacePairs& pairs, const VehicleModel& v, const Transmitters& tx,
                             const EpochPoses& poses, const Vec3& velocity, const Vec3& prior);

/// Step 7's jump check: |r − r_prev| ≤ tolerance + max_speed · dt.
bool jump_check(const Vec3& previous, const Vec3& current, double dt, double tolerance, double max_speed);

/// Step 8: v_ij = t_j − r̂ − Θ̂ᵀ s_i (Eq. 3.21), ν_ij = v_ij / |v_ij| (Eq. 3.22), with r̂ the rough
/// position moved back to the pair's reception time and Θ̂ the attitude estimate at that time
/// (poses[j].attitude * dg, dg a global-frame correction of the estimate; identity for none).
void global_vectors(FacePairs& pairs, const VehicleModel& v, const Transmitters& tx, const EpochPoses& poses,
                    const Vec3& rough_r, const Vec3& velocity, const Quaternion& dg);

/// Step 9: transmitter angle ψ_ij = arccos(−ν_ijᵀ τ_j) (Eq. 3.25); keep pairs with ψ < max_psi.
StepCount transmitter_angle_gate(RangeSet& ranges, FacePairs& pairs, const Transmitters& tx, double max_psi);

/// Step 10: Davenport's q-method on the valid pairs (unit weights, as the reference). The body vectors
/// are first rotated to the update time with the gyro-propagated attitudes (μ(now) = Θ(q_now) Θ(q_j)ᵀ μ_j),
/// so the result is the attitude at poses.now_us. `q_now` is the propagated attitude at now_us.
QMethodResult pair_attitude(const FacePairs& pairs, const EpochPoses& poses, const Quaternion& q_now,
                            double gap_tolerance);

/// Step 11: subtract the table's bias b(φ_ij, ψ_ij, |v_ij|) from every kept range of each valid pair.
void bias_correction(RangeSet& ranges, const FacePairs& pairs, const BiasTable& table);

/// Step 12 measurement list: the kept ranges of valid pairs, ordered by beacon, then face, then
/// receiver (3.4.3).
struct RangeMeasurement {
  std::int8_t tx = 0, face = 0, rx = 0;
  double z = 0.0;  ///< measured (corrected) range [m]
};
struct MeasurementList {
  int size = 0;
  std::array<RangeMeasurement, kMaxRanges> m{};
};
void order_measurements(const RangeSet& ranges, const FacePairs& pairs, MeasurementList& out);

/// ∂λ/∂r of Eqs. 3.62–3.65 for receiver σ (body) at position r, attitude q, beacon t.
Vec3 range_gradient(const Vec3& r, const Quaternion& q, const Vec3& sigma, const Vec3& t);

/// Step 12: EKF update of position and velocity (Eqs. 3.37–3.39), H of Eqs. 3.62–3.69 evaluated at
/// each transmitter's reception pose (velocity columns zero, Eqs. 3.66–3.68), R = range_variance · I
/// (Eq. 3.70). x = [r; v] at the update time. Returns false (state untouched) for no measurement,
/// a range variance that is not positive, or a result that is not finite. Costs O(M), not O(M³):
/// the M×M inverse of Eq. 3.37 is turned into a 3×3 one (thesis_steps.cpp).
bool ekf_position_update(Vec6& x, Mat6& P, const MeasurementList& meas, const VehicleModel& v, const Transmitters& tx,
                         const EpochPoses& poses, double range_variance);

}  // namespace spheres::estimation
