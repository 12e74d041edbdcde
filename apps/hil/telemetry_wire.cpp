#include "telemetry_wire.hpp"

#include <cmath>

namespace spheres::hilnode {

static_assert(hil::wire::kStateSize == spheres::kStateSize, "IDL kStateSize differs from model/state.hpp");
static_assert(hil::wire::kControlSize == spheres::kControlSize, "IDL kControlSize differs from model/state.hpp");
static_assert(hil::wire::kThrusters == 12 && hil::wire::kTasks == 4, "IDL sizes differ from TelemetryRecord");
static_assert(std::tuple_size<decltype(exec::TelemetryRecord::on_ms)>::value == 12, "on_ms size");
static_assert(std::tuple_size<decltype(exec::TelemetryRecord::overruns)>::value == 4, "overruns size");

void to_wire(const exec::TelemetryRecord& in, bool opens_test, hil::wire::Telemetry& out) {
  out.sphere(in.sphere);
  out.opens_test(opens_test);
  out.time(in.time);
  out.command_ms(in.command_ms);
  out.onboard_ms(in.onboard_ms);
  out.test_time(in.test_time);
  out.maneuver_time(in.maneuver_time);
  out.test(in.test);
  out.maneuver(in.maneuver);
  out.phase(static_cast<std::uint8_t>(in.phase));
  out.flags(in.flags);
  out.estimate(in.estimate);
  out.target(in.target);
  out.error(in.error);
  out.control(in.control);
  out.on_ms(in.on_ms);
  out.overruns(in.overruns);
  out.skipped(in.skipped);
  out.reacquisitions(in.reacquisitions);
  out.has_truth(in.has_truth);
  out.truth(in.truth);
}

bool from_wire(const hil::wire::Telemetry& in, exec::TelemetryRecord& out) {
  if (in.sphere() < 1 || in.sphere() > 3) return false;
  if (in.phase() > static_cast<std::uint8_t>(exec::Phase::NullingVelocity)) return false;
  if (!std::isfinite(in.time()) || !std::isfinite(in.test_time()) || !std::isfinite(in.maneuver_time())) return false;
  out.time = in.time();
  out.command_ms = in.command_ms();
  out.onboard_ms = in.onboard_ms();
  out.test_time = in.test_time();
  out.maneuver_time = in.maneuver_time();
  out.sphere = in.sphere();
  out.test = in.test();
  out.maneuver = in.maneuver();
  out.phase = static_cast<exec::Phase>(in.phase());
  out.flags = in.flags();
  out.estimate = in.estimate();
  out.target = in.target();
  out.error = in.error();
  out.control = in.control();
  out.on_ms = in.on_ms();
  out.overruns = in.overruns();
  out.skipped = in.skipped();
  out.reacquisitions = in.reacquisitions();
  out.has_truth = in.has_truth();
  out.truth = in.truth();
  return true;
}

void TelemetryWriter::write(const exec::TelemetryRecord& r) {
  to_wire(r, opens_test_, sample_);
  opens_test_ = false;
  sample_.seq(++seq_);
  writer_.write(sample_);
}

}  // namespace spheres::hilnode
