#include "view_feed.hpp"

#include <chrono>
#include <exception>

#include "spheres/hal/types.hpp"
#include "telemetry_wire.hpp"

namespace spheres::hilnode {

ViewFeed::ViewFeed(hil::Participant& participant, const std::string& dir) {
  for (int k = 1; k <= hal::kMaxSpheres; ++k) {
    Sphere s;
    s.id = k;
    s.reader = std::make_unique<hil::Reader<hil::Stream::telemetry>>(participant, k);
    s.csv = std::make_unique<exec::CsvSink>(dir);
    spheres_.push_back(std::move(s));
  }
  thread_ = std::thread([this] { loop(); });
}

ViewFeed::~ViewFeed() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  for (Sphere& s : spheres_) {
    try {
      s.csv->close();
    } catch (const std::exception&) {  // the error was reported when it happened, or is a view's
    }
  }
}

std::string ViewFeed::error() const { return failed_.load(std::memory_order_acquire) ? error_ : std::string(); }

void ViewFeed::loop() {
  auto last_flush = std::chrono::steady_clock::now();
  hil::wire::Telemetry t;
  try {
    while (!stop_.load()) {
      for (Sphere& s : spheres_) {
        while (s.reader->take_one(t)) {
          exec::TelemetryRecord rec;
          if (!from_wire(t, rec) || rec.sphere != s.id) {
            rejected_.fetch_add(1);
            continue;
          }
          // A file per test, as the run's: the sphere says when one opens; a ground that joined
          // mid-test (or missed that row) opens one at the first row it hears of a test. Rows
          // outside tests (test 0: powered on, station keeping) get files too, unlike a run's:
          // the panel's user wants to see the sphere before a test begins.
          if (t.opens_test() || rec.test != s.test) {
            s.csv->begin_test(rec.sphere, rec.test);
            s.test = rec.test;
          }
          s.csv->write(rec);
        }
      }
      if (std::chrono::steady_clock::now() - last_flush > std::chrono::milliseconds(200)) {
        last_flush = std::chrono::steady_clock::now();
        for (Sphere& s : spheres_) s.csv->flush();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  } catch (const std::exception& e) {
    error_ = e.what();
    failed_.store(true, std::memory_order_release);
  }
}

}  // namespace spheres::hilnode
