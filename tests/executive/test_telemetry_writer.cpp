// ThreadedSink (telemetry_writer.hpp): the lockstep's telemetry goes to the files on a thread of
// its own, in order, losing nothing, and a write error still reaches the flight's thread.
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

#include <catch2/catch.hpp>

#include "spheres/executive/telemetry_writer.hpp"

using namespace spheres;

namespace {

// Remembers what it got; holds its writer at the gate until opened; throws at record `fail_at`.
struct GatedSink final : exec::TelemetrySink {
  std::atomic<bool> open{true};
  int fail_at = -1;
  std::vector<std::pair<int, int>> tests;
  std::vector<std::int64_t> ms;
  int flushes = 0, closes = 0;
  std::thread::id writer;
  void begin_test(int sphere, int test) override { tests.emplace_back(sphere, test); }
  void write(const exec::TelemetryRecord& r) override {
    writer = std::this_thread::get_id();
    while (!open.load()) std::this_thread::sleep_for(std::chrono::microseconds(100));
    if (static_cast<int>(ms.size()) == fail_at) throw std::runtime_error("cannot write telemetry file x.csv: No space left on device");
    ms.push_back(r.onboard_ms);
  }
  void flush() override { ++flushes; }
  void close() override { ++closes; }
};

exec::TelemetryRecord record(std::int64_t ms) {
  exec::TelemetryRecord r;
  r.onboard_ms = ms;
  return r;
}

}  // namespace

TEST_CASE("ThreadedSink writes every record and test start in order on its own thread, waiting when full",
          "[executive][telemetry]") {
  GatedSink next;
  next.open = false;  // the writer stalls on the first record: the queue fills behind it
  const int n = static_cast<int>(exec::ThreadedSink::kQueue) * 3;
  std::uint64_t waits = 0;
  {
    exec::ThreadedSink sink(next);
    std::thread opener([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      next.open = true;
    });
    sink.begin_test(2, 1);
    for (int i = 0; i < n; ++i) {
      if (i == n / 2) sink.begin_test(2, 2);
      sink.write(record(i));
    }
    sink.close();  // everything written before the next sink is closed
    opener.join();
    waits = sink.waits();
    CHECK(next.closes == 1);
    CHECK(static_cast<int>(next.ms.size()) == n);
  }
  CHECK(waits > 0);  // the producer waited for room instead of dropping
  REQUIRE(static_cast<int>(next.ms.size()) == n);
  for (int i = 0; i < n; ++i) REQUIRE(next.ms[static_cast<std::size_t>(i)] == i);
  REQUIRE(next.tests == std::vector<std::pair<int, int>>{{2, 1}, {2, 2}});
  CHECK(next.writer != std::this_thread::get_id());
}

TEST_CASE("ThreadedSink hands the next sink's write error to the producer once, then drops without hanging",
          "[executive][telemetry]") {
  GatedSink next;
  next.fail_at = 5;
  next.open = false;  // held at the first record until all ten are queued: the error comes after
  exec::ThreadedSink sink(next);
  sink.begin_test(1, 1);
  for (int i = 0; i < 10; ++i) sink.write(record(i));
  next.open = true;
  // The error surfaces at the producer's next call that waits for the writer (here flush).
  REQUIRE_THROWS_WITH(sink.flush(), Catch::Contains("No space left on device") && Catch::Contains("x.csv"));
  CHECK(next.ms.size() == 5);  // the records before the failing one
  // Once reported, later calls neither throw again nor block: the run is already stopping.
  for (int i = 10; i < 1000; ++i) sink.write(record(i));
  CHECK_NOTHROW(sink.close());
  CHECK(next.ms.size() == 5);
  CHECK(next.closes == 1);
}
