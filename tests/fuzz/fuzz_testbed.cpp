// libFuzzer target: a testbed file as YAML text, read as the plant reads one
// (plant::load_plant_testbed): core's spheres::parse_testbed, the plant's ultrasound model and
// both radio channels. Each parsed channel is then built (plant::RadioChannel), whose constructor
// throws std::invalid_argument outside the ranges the parser accepts: that exception escaping
// means parser and channel disagree, a finding like a crash. Documented failure: ConfigError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "spheres/config/yaml_node.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/plant/hardware_model.hpp"
#include "spheres/plant/radio.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const spheres::config::Node root = spheres::config::Node::load_string(text, "fuzz_testbed.yaml");
    const spheres::Testbed tb = spheres::parse_testbed(root);
    (void)tb.speed_of_sound();
    (void)spheres::plant::parse_ultrasound_model(root);
    const spheres::config::Node radio = root.at("radio");
    radio.expect_keys({"sts", "stl"});
    const auto sts = spheres::plant::parse_radio_channel(radio.at("sts"));
    const auto stl = spheres::plant::parse_radio_channel(radio.at("stl"));
    const spheres::plant::RadioChannel a(spheres::hal::Channel::STS, sts, 1);
    const spheres::plant::RadioChannel b(spheres::hal::Channel::STL, stl, 2);
  } catch (const spheres::config::ConfigError&) {
  }
  return 0;
}
