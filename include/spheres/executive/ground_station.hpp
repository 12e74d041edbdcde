// The laptop control panel of the test bed (Section 5.2.5) as the spheres see it over STL: it
// sends power on, enable, begin test N, abort and power off at their scheduled test-bed times and
// records what the spheres report (test done). sphere_sim runs one in-process; sphere_ctl (HIL)
// will be the same logic over DDS.
#pragma once

#include <cstdint>
#include <vector>

#include "spheres/executive/radio_protocol.hpp"
#include "spheres/hal/hardware.hpp"
#include "spheres/sci/plan.hpp"

namespace spheres::exec {

/// Where the ground station's packets go (the plant's ground radio, or DDS).
class GroundLink {
 public:
  virtual ~GroundLink() = default;
  virtual bool send(const hal::RadioPacket& packet) = 0;
};

class GroundStation final : public hal::HardwareListener {
 public:
  /// `schedule`: the ground script, a table's ground: section (sci::Plan::ground()).
  GroundStation(std::vector<sci::GroundCommand> schedule, GroundLink& link, std::uint8_t sphere_mask);

  /// Sends every command due by test-bed time t [s]; PowerOn/PowerOff are reported to the caller
  /// through powered() (the simulation switches the spheres), the others go over STL.
  void tick(double t);
  bool powered() const { return powered_; }
  std::uint8_t done_mask() const { return done_mask_; }       ///< spheres that reported test done
  int tests_done(int sphere) const { return tests_done_[static_cast<std::size_t>(sphere)]; }
  bool schedule_finished() const { return next_ >= schedule_.size(); }
  /// Test-bed time [s] of the next command still to send; +infinity when none is left.
  double next_due() const;
  std::uint64_t malformed() const { return malformed_; }

  void on_imu(const hal::ImuSample&) override {}
  void on_ir(const hal::IrEvent&) override {}
  void on_tof(const hal::TofFrame&) override {}
  void on_radio(const hal::RadioPacket& packet) override;

 private:
  std::vector<sci::GroundCommand> schedule_;
  GroundLink& link_;
  std::uint8_t mask_;
  std::size_t next_ = 0;
  bool powered_ = false;
  std::uint8_t done_mask_ = 0;
  int tests_done_[4] = {0, 0, 0, 0};
  std::uint64_t malformed_ = 0;
};

}  // namespace spheres::exec
