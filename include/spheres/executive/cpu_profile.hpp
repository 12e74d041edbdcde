// Where a lockstep run's time goes, part by part (sphere_sim bench speed): the plant, each flight
// task, the mixer modules inside the control task, telemetry (building records in the control
// task, formatting and writing them in the background task) and the harness (everything else the
// loop does: ground script, truth bookkeeping, the scheduler itself).
//
// Lockstep only: one thread fills it, so plain counters. Every job is timed with the monotonic
// clock (a vDSO read, ~20 ns, unlike the thread CPU clock's system call), which is the thread's
// CPU time too while nothing else runs on its core. A run without a profile reads no clock for it.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>

namespace spheres::exec {

enum class ProfilePart : int { Plant, Propulsion, Pads, Control, Mixing, Telemetry, Background, Harness };
constexpr int kProfileParts = 8;

constexpr const char* profile_part_name(ProfilePart p) {
  constexpr const char* kNames[kProfileParts] = {"plant",     "propulsion", "pads",       "control",
                                                 "mixing",    "telemetry",  "background", "harness"};
  return kNames[static_cast<int>(p)];
}

struct CpuProfile {
  std::array<std::int64_t, kProfileParts> ns{};
  std::int64_t total_ns = 0;  ///< the whole loop, from its first tick to its last
  // The profile's own cost, for bench speed to take out: a timed region reads the clock twice, one
  // read falls inside the region's figure and the other outside it (in the harness for a job, in
  // the enclosing job for a region moved out of one). `reads[p]`: clock reads inside part p's
  // figure; `harness_reads`: those outside every part.
  std::array<std::uint64_t, kProfileParts> reads{};
  std::uint64_t harness_reads = 0;

  static std::int64_t now_ns() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
  void add(ProfilePart p, std::int64_t dt) {
    ns[static_cast<std::size_t>(p)] += dt;
    ++reads[static_cast<std::size_t>(p)];
    ++harness_reads;
  }
  /// Time that ran inside a job of part `from` but belongs to `to` (telemetry in the control task).
  void move(ProfilePart from, ProfilePart to, std::int64_t dt) {
    ns[static_cast<std::size_t>(from)] -= dt;
    ns[static_cast<std::size_t>(to)] += dt;
    ++reads[static_cast<std::size_t>(from)];
    ++reads[static_cast<std::size_t>(to)];
  }
  /// Clock reads in all (what the profile itself cost, at one read's cost each).
  std::uint64_t total_reads() const {
    std::uint64_t n = harness_reads;
    for (std::uint64_t r : reads) n += r;
    return n;
  }
  std::int64_t part(ProfilePart p) const { return ns[static_cast<std::size_t>(p)]; }
};

}  // namespace spheres::exec
