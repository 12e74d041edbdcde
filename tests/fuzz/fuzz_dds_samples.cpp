// libFuzzer target: the bytes of one DDS sample of the HIL wires as a reader receives them.
// Input byte 0 picks the wire type (modulo the 13 of hil::wire_type_supports(), the order of the
// IDL); the rest is the serialized payload (RTPS encapsulation header + CDR), deserialized by the
// type support the participants register. A sample read is then converted with from_wire() where
// the type has one, and a radio packet that converts is decoded as the executive does
// (exec::decode). No participant is created: bytes only. Malformed input must come back as
// false; an exception, crash or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "spheres/executive/radio_protocol.hpp"
#include "spheres/hil/convert.hpp"
#include "spheres/hil/type_support.hpp"

namespace {

using eprosima::fastdds::dds::TypeSupport;
namespace hil = spheres::hil;
namespace hal = spheres::hal;

const std::vector<TypeSupport>& types() {
  static const std::vector<TypeSupport> all = hil::wire_type_supports();
  return all;
}

void convert(const std::string& name, void* sample) {
  if (name == "spheres::hil::wire::ImuSample") {
    hal::ImuSample out;
    (void)hil::from_wire(*static_cast<hil::wire::ImuSample*>(sample), out);
  } else if (name == "spheres::hil::wire::IrEvent") {
    hal::IrEvent out;
    (void)hil::from_wire(*static_cast<hil::wire::IrEvent*>(sample), out);
  } else if (name == "spheres::hil::wire::TofFrame") {
    hal::TofFrame out;
    (void)hil::from_wire(*static_cast<hil::wire::TofFrame*>(sample), out);
  } else if (name == "spheres::hil::wire::ValveCommand") {
    hal::ValveCommand out;
    (void)hil::from_wire(*static_cast<hil::wire::ValveCommand*>(sample), out);
  } else if (name == "spheres::hil::wire::RadioPacket") {
    hal::RadioPacket out;
    if (hil::from_wire(*static_cast<hil::wire::RadioPacket*>(sample), out)) (void)spheres::exec::decode(out);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const TypeSupport& type = types()[data[0] % types().size()];
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size - 1));
  if (size > 1) std::memcpy(payload.data, data + 1, size - 1);
  payload.length = static_cast<std::uint32_t>(size - 1);
  void* sample = type->createData();
  if (type->deserialize(&payload, sample)) convert(type.get_type_name(), sample);
  type->deleteData(sample);
  return 0;
}
