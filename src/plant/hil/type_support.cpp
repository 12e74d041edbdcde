// Checked type support of the HIL wires (include/spheres/hil/type_support.hpp).
#include "spheres/hil/type_support.hpp"

#include <fastcdr/exceptions/Exception.h>

#include "spheres/hil/spheres_hilPubSubTypes.h"  // generated

namespace spheres::hil {
namespace {

// A generated PubSubType whose deserialize() turns every Fast CDR exception into "malformed":
// Fast DDS then drops the sample as it does one the generated code rejects itself.
template <class Generated>
class Checked final : public Generated {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return Generated::deserialize(payload, data);
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
  }
};

template <class Generated>
eprosima::fastdds::dds::TypeSupport checked() {
  return eprosima::fastdds::dds::TypeSupport(new Checked<Generated>());
}

}  // namespace

std::vector<eprosima::fastdds::dds::TypeSupport> wire_type_supports() {
  return {checked<wire::ImuSamplePubSubType>(),    checked<wire::IrEventPubSubType>(),
          checked<wire::TofFramePubSubType>(),     checked<wire::RadioPacketPubSubType>(),
          checked<wire::ValveCommandPubSubType>(), checked<wire::IrFlashRequestPubSubType>(),
          checked<wire::HeartbeatPubSubType>(),    checked<wire::StatusPubSubType>(),
          checked<wire::TelemetryPubSubType>(),    checked<wire::TruthPubSubType>(),
          checked<wire::GrantPubSubType>(),        checked<wire::ReportPubSubType>(),
          checked<wire::SummaryPubSubType>()};
}

}  // namespace spheres::hil
