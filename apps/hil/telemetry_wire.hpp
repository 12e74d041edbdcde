// exec::TelemetryRecord <-> wire::Telemetry (src/plant/hil/spheres_hil.idl), exact and
// allocation-free: sphere_exec publishes every record its vehicle writes, the recorder of
// sphere_hil turns them back into the same CSV bytes as sphere_sim. The wires library does not see
// the executive, so the conversion lives here, with the size checks the IDL asks for.
#pragma once

#include "spheres/executive/telemetry.hpp"
#include "spheres/hil/convert.hpp"
#include "spheres/hil/participant.hpp"

namespace spheres::hilnode {

/// `opens_test`: the record opens a test's file (TelemetrySink::begin_test came just before it).
void to_wire(const exec::TelemetryRecord& in, bool opens_test, hil::wire::Telemetry& out);
/// False (and `out` untouched) for a row no vehicle could write: an unknown phase, a sphere id
/// outside 1..3, a non-finite time.
[[nodiscard]] bool from_wire(const hil::wire::Telemetry& in, exec::TelemetryRecord& out);

/// A telemetry sink that publishes every record (sphere_exec's; the background task calls it).
class TelemetryWriter final : public exec::TelemetrySink {
 public:
  explicit TelemetryWriter(hil::Participant& participant, int sphere) : writer_(participant, sphere) {}
  void begin_test(int, int) override { opens_test_ = true; }
  void write(const exec::TelemetryRecord& r) override;
  void flush() override {}
  void close() override {}
  std::uint32_t seq() const { return seq_; }
  hil::Writer<hil::Stream::telemetry>& writer() { return writer_; }

 private:
  hil::Writer<hil::Stream::telemetry> writer_;
  hil::wire::Telemetry sample_{};
  std::uint32_t seq_ = 0;
  bool opens_test_ = false;
};

}  // namespace spheres::hilnode
