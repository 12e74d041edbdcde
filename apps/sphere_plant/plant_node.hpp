// sphere_plant's lockstep coordinator (docs/DESIGN.md §7): the in-process plant of
// sphere_sim, owning simulated time, with every sphere's flight software and the scripted ground
// in other processes on DDS. It steps the plant without waiting while no node can act, and stops
// to grant windows where one could (conservative synchronisation; the node side is
// apps/sphere_exec/exec_link.hpp):
//   a node's commands are known up to U = min(next_ms, first waking event + 1), from its latest
//   report: next_ms is the first ms it has not foreseen; a waking event is any radio delivery to
//   a sphere, or a sensor event (IMU, ToF) delivered before its wake_until_ms. The plant may step
//   [P, P + 1] while P < U for every node; at P = min U it grants every node that is behind up to
//   P (with the counts of every event up to P) and waits for the reports of those that block.
// Commands of millisecond s are applied between the steps to s and s + 1 in the order of the
// in-process lockstep (the ground's radio first, then the spheres in id order), so the plant sees
// exactly what sphere_sim's plant sees, and the telemetry is byte-identical.
// It also records: the truth joins each sphere's telemetry (the rows go to CSVs as sphere_sim
// writes them), and the run is judged with the truth into summary.json.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "simulation.hpp"
#include "spheres/hil/participant.hpp"
#include "spheres/plant/scenario.hpp"

namespace spheres::hilnode {

struct PlantNodeOptions {
  std::string table;
  std::optional<std::uint64_t> seed;
  std::string out_dir;            ///< CSVs and summary.json; empty: record nothing
  std::string record_dir;         ///< raw truth logs sphereN.truth.rawlog (src/core/RAWLOG.md); empty: none
  double wait_peers_s = 20.0;     ///< for every node at start
  double node_timeout_s = 30.0;   ///< a node that does not report for this long fails the run
  bool progress = false;
  bool realtime = false;          ///< tick at 1 kHz by the wall clock instead of granting windows
  std::string transport = "shm";  ///< for summary.json
  const std::atomic<bool>* stop = nullptr;
};

/// Runs the whole session (lockstep, or real time with `realtime`); returns the summary (also
/// written to out_dir). Throws config::ConfigError on a bad table, std::runtime_error when a node
/// breaks the protocol or does not answer; a node that vanishes mid-run ends it with exit_code 1.
sim::SimSummary run_plant(hil::Participant& participant, const PlantNodeOptions& options);

}  // namespace spheres::hilnode
