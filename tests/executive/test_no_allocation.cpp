// Real-time rule (docs/DESIGN.md §3): after start, the propulsion, PADS and control tasks neither
// allocate nor take a blocking lock. The allocation probe (tests/support/alloc_guard.hpp: malloc,
// calloc, realloc and every operator new) is armed around each of those tasks for 20 s of a flown
// test.
#include <atomic>
#include <cstdlib>
#include <thread>

#include <catch2/catch.hpp>

#include "../support/alloc_guard.hpp"
#include "scenario_support.hpp"
#include "spheres/executive/vehicle.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

TEST_CASE("propulsion, PADS and control tasks do not allocate after start", "[executive][realtime][alloc]") {
  for (auto filter : {estimation::FilterKind::Thesis, estimation::FilterKind::Mekf}) {
    INFO("filter " << (filter == estimation::FilterKind::Thesis ? "thesis" : "mekf"));
    auto o = test::lockstep_options(test::data_table("exec_hold.yaml"));
    o.filter = filter;
    sim::Simulation s(o);
    exec::Vehicle& v = s.vehicle(1);
    plant::Plant& p = s.plant();
    s.advance(9000);  // powered, enabled, test 1 started at 8 s: everything is warm
    std::size_t allocations = 0, jobs = 0;
    hal::Millis next_control = p.tick();
    for (int k = 0; k < 20000; ++k) {
      p.step();  // the plant is test equipment here: not guarded
      const hal::Millis now = p.tick();
      {
        test::AllocGuard g;
        v.propulsion_task(now);
        if (v.pads_has_work()) v.pads_task(now);
        if (now >= next_control) {
          v.control_task(now);
          next_control += v.control_period_ms();
        }
        allocations += g.allocations();
        ++jobs;
      }
      if (now % 10 == 0) v.background_task(now);  // radio and telemetry sinks: not real-time
    }
    REQUIRE(jobs == 20000);
    REQUIRE(allocations == 0);
    // The guard does catch allocations: prove it can fail.
    test::AllocGuard g;
    auto* leak = new int(3);
    REQUIRE(g.allocations() == 1);
    delete leak;
    // Eigen's aligned allocator and C code allocate with malloc (volatile: kept by the optimiser).
    void* volatile raw = std::malloc(24);
    void* volatile grown = std::realloc(raw, 4096);
    void* volatile zeroed = std::calloc(4, 8);
    REQUIRE(g.allocations() == 4);
    std::free(grown);
    std::free(zeroed);
    // The per-thread guard counts this thread only, not another thread's allocations.
    std::atomic<int> step{0};
    std::thread other([&step] {  // created before the guard: creating a thread allocates
      while (step.load() == 0) std::this_thread::yield();
      int* volatile theirs = new int(4);  // volatile: not elided
      delete theirs;
      step.store(2);
    });
    test::ThreadAllocGuard mine;
    step.store(1);
    while (step.load() != 2) std::this_thread::yield();
    REQUIRE(mine.allocations() == 0);
    other.join();
    int* volatile own = new int(5);
    REQUIRE(mine.allocations() == 1);
    delete own;
  }
}
