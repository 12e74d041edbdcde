// The DDS type support of the HIL wires: fastddsgen's generated PubSubTypes of
// src/plant/hil/spheres_hil.idl, each behind a deserialize() that refuses a malformed payload
// instead of throwing. These are the types every Participant registers (participant.cpp).
//
// Why: the generated deserialize() catches only Fast CDR's NotEnoughMemoryException (a truncated
// payload). A payload whose encapsulation header is not CDR (first byte non-zero, unknown kind)
// or whose boolean is neither 0 nor 1 made Fast CDR throw BadParamException through it, i.e. out
// of DataReader::take_next_sample into our reader loops (found by tests/fuzz/fuzz_dds_samples.cpp).
#pragma once

#include <vector>

#include <fastdds/dds/topic/TypeSupport.hpp>

namespace spheres::hil {

/// One type support per wire type (13: radio_rx and radio_tx share RadioPacket), in the order of
/// the IDL: ImuSample, IrEvent, TofFrame, RadioPacket, ValveCommand, IrFlashRequest, Heartbeat,
/// Status, Telemetry, Truth, Grant, Report, Summary. deserialize() returns false, and never throws,
/// on any payload Fast CDR cannot read.
std::vector<eprosima::fastdds::dds::TypeSupport> wire_type_supports();

}  // namespace spheres::hil
