// The type support every HIL participant registers (spheres/hil/type_support.hpp): a payload
// Fast CDR cannot read is refused (deserialize() false), never thrown through the reader. The
// fuzz target tests/fuzz/fuzz_dds_samples.cpp found the generated deserialize() letting
// BadParamException out for a bad encapsulation header and for a boolean byte other than 0/1.
#include <catch2/catch.hpp>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "spheres/hil/spheres_hil.h"
#include "spheres/hil/type_support.hpp"

using eprosima::fastdds::dds::TypeSupport;
using eprosima::fastrtps::rtps::SerializedPayload_t;

namespace {

// A type support's sample, created and deleted by the type itself (as Fast DDS does).
struct Sample {
  const TypeSupport& type;
  void* data;
  explicit Sample(const TypeSupport& t) : type(t), data(t->createData()) {}
  ~Sample() { type->deleteData(data); }
  Sample(const Sample&) = delete;
  Sample& operator=(const Sample&) = delete;
};

// SerializedPayload_t owns its buffer and has no copy of its own: filled in place, never returned.
void serialize(const TypeSupport& type, void* data, SerializedPayload_t& payload) {
  payload.reserve(type->getSerializedSizeProvider(data)());
  REQUIRE(type->serialize(data, &payload));
}

const TypeSupport& find_type(const std::vector<TypeSupport>& all, const std::string& name) {
  for (const TypeSupport& t : all)
    if (t.get_type_name() == name) return t;
  FAIL("no type support named " << name);
  return all.front();
}

}  // namespace

TEST_CASE("Every wire type refuses a payload whose encapsulation header is not CDR", "[hil][type_support]") {
  const std::vector<TypeSupport> types = spheres::hil::wire_type_supports();
  REQUIRE(types.size() == 13);
  for (const TypeSupport& type : types) {
    INFO(type.get_type_name());
    Sample written(type);
    SerializedPayload_t payload;
    serialize(type, written.data, payload);
    Sample read(type);
    // Control: the sample as written is read back (a deserialize that refused everything would
    // pass the checks below).
    REQUIRE(type->deserialize(&payload, read.data));

    // RTPS encapsulation: byte 0 is always 0; byte 1 the representation (0 CDR_BE, 1 CDR_LE).
    const std::pair<std::size_t, unsigned char> corruptions[] = {{0, 0x01}, {1, 0x7F}};
    for (const auto& [index, value] : corruptions) {
      SerializedPayload_t bad;
      serialize(type, written.data, bad);
      bad.data[index] = value;
      bool ok = true;
      REQUIRE_NOTHROW(ok = type->deserialize(&bad, read.data));
      CHECK_FALSE(ok);
    }
  }
}

TEST_CASE("A boolean byte other than 0 or 1 makes the sample malformed, not an exception", "[hil][type_support]") {
  const std::vector<TypeSupport> types = spheres::hil::wire_type_supports();
  const TypeSupport& type = find_type(types, "spheres::hil::wire::Grant");
  // Where end_of_run lies in the CDR bytes: the one byte that differs between false and true
  // (found from the encoder, not from a hand-computed offset).
  spheres::hil::wire::Grant g;
  g.end_of_run(false);
  SerializedPayload_t off, on;
  serialize(type, &g, off);
  g.end_of_run(true);
  serialize(type, &g, on);
  REQUIRE(off.length == on.length);
  std::vector<std::size_t> differ;
  for (std::size_t i = 0; i < on.length; ++i)
    if (off.data[i] != on.data[i]) differ.push_back(i);
  REQUIRE(differ.size() == 1);
  REQUIRE(on.data[differ[0]] == 1);

  spheres::hil::wire::Grant read;
  REQUIRE(type->deserialize(&on, &read));
  CHECK(read.end_of_run());

  on.data[differ[0]] = 2;
  bool ok = true;
  REQUIRE_NOTHROW(ok = type->deserialize(&on, &read));
  CHECK_FALSE(ok);
}
