#include "spheres/estimation/measurements.hpp"

#include <cmath>

namespace spheres::estimation {

int RangeSet::count(int t, int f) const {
  int n = 0;
  for (int r = 0; r < kRx; ++r) n += has(t, f, r) ? 1 : 0;
  return n;
}
int RangeSet::count(int t) const {
  int n = 0;
  for (int f = 0; f < kFaces; ++f) n += count(t, f);
  return n;
}
int RangeSet::count() const {
  int n = 0;
  for (int t = 0; t < kTx; ++t) n += count(t);
  return n;
}

Transmitters::Transmitters() {
  position.fill(Vec3::Zero());
  pointing.fill(Vec3::UnitX());
}

Transmitters Transmitters::from_testbed(const Testbed& testbed) {
  Transmitters tx;
  for (std::size_t j = 0; j < testbed.beacons.size() && j < static_cast<std::size_t>(hal::kBeacons); ++j) {
    tx.position[j] = testbed.beacons[j].position;
    tx.pointing[j] = testbed.beacons[j].pointing;
    tx.ping_delay[j] = testbed.beacons[j].ping_delay;
    tx.timing_offset[j] = testbed.beacons[j].timing_offset;
    tx.known[j] = true;
  }
  for (std::size_t k = 0; k < static_cast<std::size_t>(hal::kMaxSpheres); ++k)
    tx.ping_delay[static_cast<std::size_t>(hal::kBeacons) + k] = testbed.sphere_ping_delays[k];
  return tx;
}

StepCount tof_to_ranges(const hal::TofFrame& frame, double c, RangeSet& out, int first_tx, int last_tx) {
  const Transmitters no_offsets;  // a few hundred bytes on the stack; nothing allocated
  return tof_to_ranges(frame, c, no_offsets, out, first_tx, last_tx);
}

StepCount tof_to_ranges(const hal::TofFrame& frame, double c, const Transmitters& tx, RangeSet& out, int first_tx,
                        int last_tx) {
  StepCount n;
  out.flash_t_us = frame.flash_t_us;
  out.speed_of_sound = c;
  for (auto& face_masks : out.mask) face_masks.fill(0);
  for (int t = 0; t < kTx; ++t) {
    for (int f = 0; f < kFaces; ++f) {
      for (int r = 0; r < kRx; ++r) {
        if (!frame.is_valid(t, f, r)) continue;
        if (t < first_tx || t > last_tx) continue;
        const double tof = frame.tof[t][f][r] - tx.timing_offset[static_cast<std::size_t>(t)];
        if (!std::isfinite(tof) || tof < 0.0 || !std::isfinite(c)) {
          ++n.rejected;
          continue;
        }
        out.range[t][f][r] = tof * c;
        out.keep(t, f, r);
        ++n.kept;
      }
    }
  }
  return n;
}

StepCount range_gate(RangeSet& ranges, double min, double max) {
  StepCount n;
  for (int t = 0; t < kTx; ++t)
    for (int f = 0; f < kFaces; ++f)
      for (int r = 0; r < kRx; ++r) {
        if (!ranges.has(t, f, r)) continue;
        const double x = ranges.range[t][f][r];
        if (x >= min && x <= max) {
          ++n.kept;
        } else {
          ranges.drop(t, f, r);
          ++n.rejected;
        }
      }
  return n;
}

hal::Micros reception_time_us(const RangeSet& ranges, const Transmitters& tx, int t) {
  double sum = 0.0;
  int n = 0;
  for (int f = 0; f < kFaces; ++f)
    for (int r = 0; r < kRx; ++r)
      if (ranges.has(t, f, r)) {
        sum += ranges.range[t][f][r];
        ++n;
      }
  double seconds = tx.ping_delay[static_cast<std::size_t>(t)] + tx.timing_offset[static_cast<std::size_t>(t)];
  if (n > 0 && ranges.speed_of_sound > 0.0) seconds += sum / n / ranges.speed_of_sound;
  if (!std::isfinite(seconds)) seconds = 0.0;
  return ranges.flash_t_us + static_cast<hal::Micros>(std::llround(seconds * 1e6));
}

bool all_finite(const State& s) {
  return s.position.allFinite() && s.velocity.allFinite() && s.attitude.v.allFinite() && s.rate.allFinite();
}

}  // namespace spheres::estimation
