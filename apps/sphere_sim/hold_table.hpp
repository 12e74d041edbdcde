// A generated maneuver table for benchmarks that fly for a set time: N spheres station-keep.
#pragma once

#include <string>

#include <fmt/core.h>

namespace spheres::app {

// Sphere k holds at one of two points 10 cm apart, switching every 900 s, until the duration
// limit ends the run (the test never ends by itself). `pads_filter` (e.g. "mekf") sets the
// table's `pads: {filter: …}`; none leaves the default, the thesis filter.
inline std::string hold_table(int spheres, double seconds, const char* pads_filter = nullptr) {
  static const char* const kPlaces[3] = {"[0.7, 1.0, 1.0]", "[1.3, 1.0, 1.0]", "[1.0, 1.4, 1.0]"};
  static const char* const kOther[3] = {"[0.7, 1.1, 1.0]", "[1.3, 0.9, 1.0]", "[1.1, 1.4, 1.0]"};
  std::string t = fmt::format(
      "format: spheres/1\nname: hold\ntestbed: iss\nvehicle: flight\nplugins: []\n"
      "simulation: {{seed: 7, duration_limit: {}}}\n"
      "ground:\n  - {{at: 0.0, cmd: power_on}}\n  - {{at: 2.0, cmd: enable}}\n  - {{at: 5.0, cmd: begin_test, test: 1}}\n"
      "spheres:\n",
      seconds);
  if (pads_filter) t.insert(t.find("ground:"), fmt::format("pads: {{filter: {}}}\n", pads_filter));
  for (int i = 0; i < spheres; ++i) {
    std::string hold;
    for (const char* at : {kPlaces[i], kOther[i]})
      hold += fmt::format(
          "          - sequence:\n"
          "              - regulate_specified: {{position: {}, quaternion: [0, 0, 0, 1]}}\n"
          "              - control_attitude_nlpd: {{gain_angle: 0.03, gain_rate: 0.06}}\n"
          "              - control_position_pd: {{gain_pos: 2.0, gain_vel: 4.0}}\n"
          "              - mix_simple: {{min_pulse_ms: 15}}\n"
          "              - terminate_elapsed: {{time: 900}}\n"
          "              - goto_maneuver: {{maneuver: {}}}\n",
          at, at == kPlaces[i] ? 2 : 1);
    t += fmt::format(
        "  - id: {}\n{}    true_initial_state: {{position: {}, quaternion: [0, 0, 0, 1]}}\n"
        "    init: {{position: {}, quaternion: [0, 0, 0, 1], control_frequency: 10}}\n"
        "    tests:\n      - test: 1\n        maneuvers:\n{}",
        i + 1, i == 0 ? "    pads_master: true\n" : "", kPlaces[i], kPlaces[i], hold);
  }
  return t;
}

}  // namespace spheres::app
