// PADS global element (Section 3.2.2, Fig. 3-2): after an IR flash each transmitter (five wall
// beacons, then each sphere's own) waits its slot and pings; each receiver hears the pulse after
// path length / speed of sound, plus white noise, plus a bias growing with the receiver angle φ,
// the transmitter angle ψ and the range (3.3.2), or not at all when its face looks away (φ beyond
// the receiver cone), the transmitter points away (ψ beyond its cone), or a sphere body blocks
// the path. A fraction of receptions are late echoes.
#pragma once

#include <array>
#include <vector>

#include "spheres/hal/types.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/plant/hardware_model.hpp"
#include "spheres/plant/random.hpp"
#include "spheres/plant/world.hpp"

namespace spheres::plant {

struct Transmitter {
  Vec3 position = Vec3::Zero();   ///< global
  Vec3 pointing = Vec3::UnitX();  ///< unit normal τ, global
  double timing_offset = 0.0;     ///< [s] the pulse leaves this late after its slot (Beacon::timing_offset)
};

/// A sphere body that can block a path: centre and radius.
struct Occluder {
  Vec3 center = Vec3::Zero();
  double radius = 0.0;
};

/// Geometry of one transmitter → receiver path, noise-free. Cosines, not angles: the cone tests
/// and the bias law need only cos φ and cos ψ, and acos is the costliest thing on this path.
struct PathGeometry {
  double range = 0.0;     ///< [m]
  double cos_phi = 1.0;   ///< receiver angle φ (Eq. 3.23)
  double cos_psi = 1.0;   ///< transmitter angle ψ (Eq. 3.25)
  bool blocked = false;   ///< a sphere body is in the way
  double phi() const;     ///< [rad]
  double psi() const;     ///< [rad]
};

/// True when the segment a→b passes closer than o.radius to o.center.
bool segment_hits(const Vec3& a, const Vec3& b, const Occluder& o);

PathGeometry path_geometry(const Transmitter& tx, const Vec3& receiver, const Vec3& face_normal,
                           const std::vector<Occluder>& occluders);

/// The transmitter on sphere s: the centre of its transmitter face, pointing along the face normal.
Transmitter sphere_transmitter(const VehicleModel& v, const BodyState& s);

/// What Ultrasound::measure needs of a vehicle's receivers beyond its model, worked out once.
struct ReceiverGeometry {
  double own_radius = 0.0;  ///< [m] the own body that blocks paths: a sphere just inside the receiver faces
  double reach = 0.0;       ///< [m] the farthest receiver from the body origin
  /// Face i's receivers all lie farther out along its normal than own_radius (with a margin): a
  /// path that leaves such a receiver inside the receiver cone (< 90°) cannot cross the own body.
  std::array<bool, hal::kFaces> clear_of_own{};
};
ReceiverGeometry receiver_geometry(const VehicleModel& v);

class Ultrasound {
 public:
  /// The speed of sound from `testbed`; the errors from `model` (copied).
  Ultrasound(const Testbed& testbed, const UltrasoundModel& model, RandomStream rng);

  /// Fills frame.tof[tx][face][rx] for every receiver of a sphere (vehicle v, truth s at the
  /// ping). `occluders` are the other spheres' bodies; the sphere's own body is added here. The
  /// receiver's motion during the flight is followed (position and attitude extrapolated).
  void measure(int tx_index, const Transmitter& tx, const VehicleModel& v, const BodyState& s,
               const std::vector<Occluder>& occluders, hal::TofFrame& frame);
  /// The same with v's receiver geometry worked out beforehand (receiver_geometry(v)).
  void measure(int tx_index, const Transmitter& tx, const VehicleModel& v, const ReceiverGeometry& geometry,
               const BodyState& s, const std::vector<Occluder>& occluders, hal::TofFrame& frame);

  /// Noise-free range bias for a path (m): the (φ, ψ, range) law of the ultrasound model.
  double bias(const PathGeometry& g) const;

  std::uint64_t receptions() const { return receptions_; }
  std::uint64_t echoes() const { return echoes_; }

 private:
  UltrasoundModel model_;
  RandomStream rng_;
  double c_;  // speed of sound [m/s]
  double cos_rx_, cos_tx_;  // cosines of the receiver's and the transmitter's cone half-angles
  std::uint64_t receptions_ = 0;
  std::uint64_t echoes_ = 0;
};

}  // namespace spheres::plant
