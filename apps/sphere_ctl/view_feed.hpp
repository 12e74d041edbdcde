// sphere_ctl --view: the spheres' telemetry as the ground hears it on the wires, written into a
// folder as the run's CSVs are (one exec::CsvSink per sphere, the same columns and numbers),
// flushed every 0.2 s, for sphere_view --follow to draw. It is what a ground station sees: the
// spheres' estimates, targets and on-times, no truth (the view then draws the estimate solid).
// A thread of its own polls the readers; the panel and the flight wait for nothing here.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "spheres/executive/telemetry.hpp"
#include "spheres/hil/participant.hpp"

namespace spheres::hilnode {

class ViewFeed {
 public:
  /// Subscribes to the telemetry of spheres 1..hal::kMaxSpheres and writes into `dir` (created).
  ViewFeed(hil::Participant& participant, const std::string& dir);
  ~ViewFeed();  ///< stops the thread, closes the files
  ViewFeed(const ViewFeed&) = delete;
  ViewFeed& operator=(const ViewFeed&) = delete;

  std::uint64_t rejected() const { return rejected_.load(); }  ///< samples no vehicle could send
  /// The write error that stopped the feed (a full disk), or "".
  std::string error() const;

 private:
  struct Sphere {
    int id = 0;
    std::unique_ptr<hil::Reader<hil::Stream::telemetry>> reader;
    std::unique_ptr<exec::CsvSink> csv;
    int test = -1;  ///< the test of the file open, -1 before the first row
  };
  void loop();

  std::vector<Sphere> spheres_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> rejected_{0};
  std::atomic<bool> failed_{false};
  std::string error_;  // written by the thread before failed_ is set
  std::thread thread_;
};

}  // namespace spheres::hilnode
