// The seed corpus of tests/fuzz/fuzz_dds_samples (written by tests/fuzz/make_corpus.py from the
// IDL's layout, not by Fast CDR) holds samples a reader accepts: each seed deserializes with the
// type its selector byte names, and converts with from_wire. Seeds that were refused would only
// exercise the rejection paths.
#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "spheres/hil/convert.hpp"
#include "spheres/hil/type_support.hpp"

using namespace spheres;

TEST_CASE("every fuzz seed of the DDS samples is a sample the wires accept", "[hil][fuzz_seeds]") {
  const std::filesystem::path dir = std::filesystem::path(SPHERES_TEST_DATA_DIR) / ".." / "fuzz" / "corpus" / "dds_samples";
  const auto types = hil::wire_type_supports();
  int seeds = 0, converted = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    INFO(entry.path().filename().string());
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    REQUIRE(bytes.size() > 5);
    REQUIRE(static_cast<std::size_t>(bytes[0]) < types.size());  // the target reads it modulo 13; a seed names its type exactly
    const auto& type = types[bytes[0]];
    // The seed is named for its type (ImuSample.cdr is an ImuSample).
    CHECK(type.get_type_name() == "spheres::hil::wire::" + entry.path().stem().string());
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size() - 1));
    std::memcpy(payload.data, bytes.data() + 1, bytes.size() - 1);
    payload.length = static_cast<std::uint32_t>(bytes.size() - 1);
    void* sample = type->createData();
    const bool read = type->deserialize(&payload, sample);
    CHECK(read);
    const std::string name = type.get_type_name();
    if (read && name == "spheres::hil::wire::ImuSample") {
      hal::ImuSample out;
      CHECK(hil::from_wire(*static_cast<hil::wire::ImuSample*>(sample), out));
      CHECK(out.t_us == 100000);
      ++converted;
    } else if (read && name == "spheres::hil::wire::TofFrame") {
      hal::TofFrame out;
      CHECK(hil::from_wire(*static_cast<hil::wire::TofFrame*>(sample), out));
      CHECK(out.is_valid(0, 0, 0));
      CHECK(out.is_valid(5, 2, 3));
      ++converted;
    } else if (read && name == "spheres::hil::wire::RadioPacket") {
      hal::RadioPacket out;
      CHECK(hil::from_wire(*static_cast<hil::wire::RadioPacket*>(sample), out));
      CHECK(out.length == 5);
      ++converted;
    } else if (read && name == "spheres::hil::wire::ValveCommand") {
      hal::ValveCommand out;
      CHECK(hil::from_wire(*static_cast<hil::wire::ValveCommand*>(sample), out));
      CHECK(out.open_mask == 0x0003);
      ++converted;
    } else if (read && name == "spheres::hil::wire::IrEvent") {
      hal::IrEvent out;
      CHECK(hil::from_wire(*static_cast<hil::wire::IrEvent*>(sample), out));
      CHECK(out.source == 1);
      ++converted;
    }
    type->deleteData(sample);
    ++seeds;
  }
  CHECK(seeds >= 8);
  CHECK(converted == 5);
}
