// A telemetry sink that hands its records to a writer thread of its own, which formats and writes
// them into the next sink (a CsvSink): in lockstep the flight's one thread then only copies each
// record into a queue, and the formatting (std::to_chars of ~100 numbers a row) runs on another
// core. The queue is bounded and lossless, as the raw logs' Lossless policy: a producer that
// finds it full waits for room (lockstep is not real time), so the files hold every record in
// order and stay a deterministic function of the flight.
//
// Errors: the writer keeps the first exception the next sink throws (a full disk) and stops
// writing; the producer's next call rethrows it, so the run stops with the file named as before.
// flush() and close() wait until everything queued is written, then act on the next sink from
// the caller's thread (the writer is idle then).
#pragma once

#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "spheres/executive/telemetry.hpp"

namespace spheres::exec {

class ThreadedSink final : public TelemetrySink {
 public:
  static constexpr std::size_t kQueue = 256;  ///< records; 25 s of one sphere at 10 Hz
  static constexpr std::chrono::milliseconds kPoll{5};  ///< how often an idle writer looks
  explicit ThreadedSink(TelemetrySink& next);
  ~ThreadedSink() override;
  ThreadedSink(const ThreadedSink&) = delete;
  ThreadedSink& operator=(const ThreadedSink&) = delete;
  void begin_test(int sphere, int test) override;
  void write(const TelemetryRecord& r) override;
  void flush() override;
  void close() override;
  /// Times a producer found the queue full and waited.
  std::uint64_t waits() const { return waits_; }

 private:
  struct Item {
    bool begin = false;  // begin_test(sphere, test) instead of a record
    int sphere = 0, test = 0;
    TelemetryRecord record;
  };
  void push(const Item& item);
  void drain();           // waits until the writer has written everything queued
  void rethrow_once();    // the writer's error, to the producer, once
  void run();

  TelemetrySink& next_;
  std::mutex mutex_;
  std::condition_variable has_work_, has_room_;
  std::vector<Item> queue_;  // ring of kQueue, allocated before the first record
  std::size_t head_ = 0, size_ = 0;
  bool busy_ = false;        // the writer holds an item it took
  bool stop_ = false;
  std::exception_ptr error_;
  bool error_reported_ = false;
  std::uint64_t waits_ = 0;
  std::thread thread_;
};

}  // namespace spheres::exec
