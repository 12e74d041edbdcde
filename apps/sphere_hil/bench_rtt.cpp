#include "bench_rtt.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "spheres/hil/participant.hpp"

namespace spheres::hilnode {
namespace {

using Clock = std::chrono::steady_clock;

double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0.0;
  const auto i = static_cast<std::size_t>(p / 100.0 * static_cast<double>(sorted.size() - 1) + 0.5);
  return sorted[std::min(i, sorted.size() - 1)];
}

}  // namespace

int bench_rtt(const RttOptions& o) {
  hil::set_intraprocess_delivery(false);  // both ends are in this process: use the transport
  const auto created = Clock::now();
  hil::Participant plant(o.wires.participant("sphere_hil rtt plant", "plant"));
  hil::Participant node(o.wires.participant("sphere_hil rtt s1", hil::sphere_identity(1)));
  hil::Writer<hil::Stream::grant> grant_out(plant, 1);
  hil::Writer<hil::Stream::report> report_out(node, 1);
  std::mutex mutex;
  std::condition_variable answered_cv;
  std::uint32_t answered = 0;
  hil::Reader<hil::Stream::report> report_in(plant, 1, [&](const hil::wire::Report& r) {
    hil::wire::Grant g;
    g.sphere(1);
    g.seq(r.seq());
    grant_out.write(g);
  });
  hil::Reader<hil::Stream::grant> grant_in(node, 1, [&](const hil::wire::Grant& g) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      answered = g.seq();
    }
    answered_cv.notify_one();
  });
  const auto match_timeout = std::chrono::seconds(20);
  if (!report_out.wait_matched(1, match_timeout) || !grant_out.wait_matched(1, match_timeout))
    throw std::runtime_error("the two participants did not match within 20 s");
  const double match_ms = std::chrono::duration<double, std::milli>(Clock::now() - created).count();

  std::vector<double> trips_us;
  trips_us.reserve(static_cast<std::size_t>(o.trips));
  const int warmup = std::min(200, o.trips);
  int lost = 0;
  for (int i = 1; i <= warmup + o.trips; ++i) {
    hil::wire::Report r;
    r.sphere(1);
    r.seq(static_cast<std::uint32_t>(i));
    const auto t0 = Clock::now();
    report_out.write(r);
    std::unique_lock<std::mutex> lock(mutex);
    const bool ok = answered_cv.wait_for(lock, std::chrono::seconds(1), [&] { return answered == static_cast<std::uint32_t>(i); });
    const auto t1 = Clock::now();
    if (!ok) {
      ++lost;
      break;
    }
    if (i > warmup) trips_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  std::sort(trips_us.begin(), trips_us.end());
  nlohmann::json j = {{"transport", o.wires.transport},
                      {"secure", o.wires.secure},
                      {"trips", trips_us.size()},
                      {"unanswered", lost},
                      {"match_ms", match_ms},
                      {"p50_us", percentile(trips_us, 50)},
                      {"p99_us", percentile(trips_us, 99)},
                      {"p999_us", percentile(trips_us, 99.9)},
                      {"max_us", trips_us.empty() ? 0.0 : trips_us.back()}};
  if (o.json) {
    fmt::print("{}\n", j.dump(2));
  } else {
    fmt::print("round trip over {}{}: {} trips, p50 {:.0f} us, p99 {:.0f} us, p99.9 {:.0f} us, max {:.0f} us; matched after "
               "{:.0f} ms\n",
               o.wires.transport, o.wires.secure ? " with DDS Security" : "", trips_us.size(), j["p50_us"].get<double>(),
               j["p99_us"].get<double>(), j["p999_us"].get<double>(), j["max_us"].get<double>(), match_ms);
  }
  if (lost) fmt::print(stderr, "sphere_hil bench rtt: trip {} got no answer within 1 s\n", trips_us.size() + 1);
  return lost ? 1 : 0;
}

}  // namespace spheres::hilnode
