// libFuzzer target: a vehicle file as YAML text, read as sphere_sim reads one
// (plant::load_plant_vehicle): core's spheres::parse_vehicle, then the plant's
// parse_hardware_model of the same document, then the mass properties at half and empty tank
// (what the plant computes from the parsed figures). The documented failure is
// config::ConfigError; anything else is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "spheres/config/yaml_node.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/plant/hardware_model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const spheres::config::Node root = spheres::config::Node::load_string(text, "fuzz_vehicle.yaml");
    const spheres::VehicleModel v = spheres::parse_vehicle(root);
    (void)spheres::plant::parse_hardware_model(root, v);
    (void)spheres::mass_properties(v, 0.5 * v.propellant.initial_mass);
    (void)spheres::mass_properties(v, 0.0);
  } catch (const spheres::config::ConfigError&) {
  }
  return 0;
}
