// exec::SessionRecorder: a hal::Hardware decorator that the flight software
// cannot tell from its hardware — every call and event goes through unchanged and in order — and
// that copies sensor events and valve commands into a raw log; lossless policy waits for a full
// ring, real-time policy drops and counts; the producer side never allocates; a write error is
// reported at stop().
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include <catch2/catch.hpp>

#include "../support/alloc_guard.hpp"
#include "spheres/executive/session_recorder.hpp"
#include "spheres/record/rawlog.hpp"
#include "../support/scratch.hpp"

using namespace spheres;
using exec::RecordPolicy;
using exec::SessionRecorder;

namespace {

std::string scratch(const std::string& name) {
  const auto d = ::spheres::test::scratch_root("spheres-recorder");
  std::filesystem::create_directories(d);
  return (d / name).string();
}

template <class T>
bool same_bytes(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

/// Hardware that logs every call made to it, and emits events to whoever listens.
struct FakeHardware final : hal::Hardware {
  struct SetListener { hal::HardwareListener* l; };
  struct SetValves { hal::ValveCommand c; };
  struct Flash {};
  struct Radio { hal::RadioPacket p; };
  using Call = std::variant<SetListener, SetValves, Flash, Radio>;
  std::vector<Call> calls;
  hal::Micros now = 0;
  bool radio_accepts = true;
  hal::HardwareListener* listener = nullptr;

  FakeHardware() { calls.reserve(4096); }
  hal::Micros now_us() const override { return now; }
  void set_listener(hal::HardwareListener* l) override {
    listener = l;
    calls.emplace_back(SetListener{l});
  }
  void set_valves(const hal::ValveCommand& c) override { calls.emplace_back(SetValves{c}); }
  void request_ir_flash() override { calls.emplace_back(Flash{}); }
  bool radio_send(const hal::RadioPacket& p) override {
    calls.emplace_back(Radio{p});
    return radio_accepts;
  }
};

/// A listener that keeps every event it hears, in order.
struct FakeListener final : hal::HardwareListener {
  std::vector<std::variant<hal::ImuSample, hal::IrEvent, hal::TofFrame, hal::RadioPacket>> events;
  void on_imu(const hal::ImuSample& s) override { events.emplace_back(s); }
  void on_ir(const hal::IrEvent& e) override { events.emplace_back(e); }
  void on_tof(const hal::TofFrame& f) override { events.emplace_back(f); }
  void on_radio(const hal::RadioPacket& p) override { events.emplace_back(p); }
};

hal::ImuSample imu_at(hal::Micros t) {
  hal::ImuSample s;
  s.t_us = t;
  s.accel = {1e-3 * static_cast<double>(t), -2.0, 3.5};
  s.gyro = {0.25, -0.5, static_cast<double>(t % 7)};
  s.gyro_saturated = static_cast<std::uint8_t>(t % 8);
  return s;
}

}  // namespace

TEST_CASE("session recorder forwards every call and event unchanged and in order", "[executive][record]") {
  const std::string path = scratch("forward.rawlog");
  FakeHardware hw;
  FakeListener vehicle;
  hal::ImuSample imu = imu_at(10000);
  hal::IrEvent ir{20000, 2};
  hal::TofFrame tof;
  tof.flash_t_us = 20000;
  tof.tof[1][2][3] = 4.5e-3;
  tof.valid[1][2] = 0x08;
  tof.tof[6][0][0] = 1.25e-3;
  tof.valid[6][0] = 0x01;
  hal::RadioPacket packet;
  packet.channel = hal::Channel::STL;
  packet.from = 2;
  packet.to_mask = 0x05;
  packet.length = 3;
  packet.payload[0] = 7;
  packet.payload[2] = 9;
  {
    SessionRecorder rec(hw, path, {{"kind", "sensors"}}, RecordPolicy::Lossless);
    rec.set_listener(&vehicle);
    REQUIRE(hw.calls.size() == 1);
    // It interposes itself: the hardware's events come to the recorder, which passes them on.
    CHECK(std::get<FakeHardware::SetListener>(hw.calls[0]).l == &rec);
    hw.now = 1000;
    CHECK(rec.now_us() == 1000);
    rec.set_valves({1, 0x0003});
    hw.now = 2000;
    rec.request_ir_flash();
    hw.radio_accepts = false;
    CHECK_FALSE(rec.radio_send(packet));  // the hardware's answer, unchanged
    hw.radio_accepts = true;
    CHECK(rec.radio_send(packet));
    hw.now = 3000;
    rec.set_valves({4, 0x0800});
    hw.listener->on_imu(imu);
    hw.listener->on_ir(ir);
    hw.listener->on_tof(tof);
    hw.listener->on_radio(packet);
    rec.set_listener(nullptr);
    const exec::RecorderStats st = rec.stop();
    CHECK(st.written == 5);  // radio is not recorded
    CHECK(st.dropped == 0);
  }
  // The hardware saw exactly the flight software's calls.
  REQUIRE(hw.calls.size() == 7);
  const auto& v1 = std::get<FakeHardware::SetValves>(hw.calls[1]).c;
  CHECK((v1.at_ms == 1 && v1.open_mask == 0x0003));
  CHECK(std::holds_alternative<FakeHardware::Flash>(hw.calls[2]));
  CHECK(same_bytes(std::get<FakeHardware::Radio>(hw.calls[3]).p, packet));
  CHECK(same_bytes(std::get<FakeHardware::Radio>(hw.calls[4]).p, packet));
  const auto& v2 = std::get<FakeHardware::SetValves>(hw.calls[5]).c;
  CHECK((v2.at_ms == 4 && v2.open_mask == 0x0800));
  CHECK(std::get<FakeHardware::SetListener>(hw.calls[6]).l == nullptr);
  // The vehicle heard exactly the hardware's events.
  REQUIRE(vehicle.events.size() == 4);
  CHECK(same_bytes(std::get<hal::ImuSample>(vehicle.events[0]), imu));
  CHECK(same_bytes(std::get<hal::IrEvent>(vehicle.events[1]), ir));
  CHECK(same_bytes(std::get<hal::TofFrame>(vehicle.events[2]), tof));
  CHECK(same_bytes(std::get<hal::RadioPacket>(vehicle.events[3]), packet));
  // And the log holds the sensor events and the valve commands with the onboard time of the call.
  const record::RawLog log = record::read_rawlog(path);
  CHECK(log.header["kind"] == "sensors");
  CHECK(log.header["policy"] == "lossless");
  REQUIRE(log.imu.size() == 1);
  CHECK(same_bytes(log.imu[0], imu));
  REQUIRE(log.ir.size() == 1);
  CHECK((log.ir[0].t_us == 20000 && log.ir[0].source == 2));
  REQUIRE(log.tof.size() == 1);
  const hal::TofFrame back = record::to_frame(log.tof[0]);
  CHECK(back.valid == tof.valid);
  CHECK(back.tof[1][2][3] == 4.5e-3);
  CHECK(back.tof[6][0][0] == 1.25e-3);
  REQUIRE(log.valves.size() == 2);
  CHECK((log.valves[0].issued_us == 1000 && log.valves[0].command.at_ms == 1 && log.valves[0].command.open_mask == 3));
  CHECK((log.valves[1].issued_us == 3000 && log.valves[1].command.at_ms == 4 && log.valves[1].command.open_mask == 0x0800));
  CHECK(log.end.dropped == 0);
}

TEST_CASE("session recorder, lossless: a producer whose ring is full waits for the writer, nothing lost",
          "[executive][record]") {
  const std::string path = scratch("lossless.rawlog");
  FakeHardware hw;
  FakeListener vehicle;
  vehicle.events.reserve(SessionRecorder::kImuSlots + 200);
  SessionRecorder rec(hw, path, {{"kind", "sensors"}}, RecordPolicy::Lossless);
  rec.set_listener(&vehicle);
  rec.hold_writer(true);  // a stalled disk: the IMU ring fills
  constexpr std::size_t kSent = SessionRecorder::kImuSlots + 100;
  std::atomic<std::size_t> done{0};
  std::thread hardware_thread([&] {
    for (std::size_t k = 0; k < kSent; ++k) {
      hw.listener->on_imu(imu_at(static_cast<hal::Micros>(10000 * (k + 1))));
      done.store(k + 1);
    }
  });
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (done.load() < SessionRecorder::kImuSlots && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  // The ring holds kImuSlots; the next sample waits (the vehicle already has it: forwarded first).
  CHECK(done.load() == SessionRecorder::kImuSlots);
  rec.hold_writer(false);
  hardware_thread.join();
  CHECK(done.load() == kSent);
  CHECK(vehicle.events.size() == kSent);
  const exec::RecorderStats st = rec.stop();
  CHECK(st.dropped == 0);
  CHECK(st.waits >= 1);
  CHECK(st.imu == kSent);
  const record::RawLog log = record::read_rawlog(path);
  REQUIRE(log.imu.size() == kSent);
  for (std::size_t k = 0; k < kSent; ++k) REQUIRE(same_bytes(log.imu[k], imu_at(static_cast<hal::Micros>(10000 * (k + 1)))));
  CHECK(log.end.dropped == 0);
}

TEST_CASE("session recorder, real time: a full ring drops and counts, the count reaches the End record",
          "[executive][record]") {
  const std::string path = scratch("realtime.rawlog");
  FakeHardware hw;
  FakeListener vehicle;
  vehicle.events.reserve(SessionRecorder::kImuSlots + 64);
  SessionRecorder rec(hw, path, {{"kind", "sensors"}}, RecordPolicy::Realtime);
  rec.set_listener(&vehicle);
  rec.hold_writer(true);
  constexpr std::size_t kSent = SessionRecorder::kImuSlots + 7;
  for (std::size_t k = 0; k < kSent; ++k) hw.listener->on_imu(imu_at(static_cast<hal::Micros>(k)));
  CHECK(rec.dropped() == 7);
  CHECK(vehicle.events.size() == kSent);  // the flight software lost nothing
  // Valve commands have a ring of their own: not affected by the full IMU ring.
  rec.set_valves({1, 1});
  CHECK(rec.dropped() == 7);
  rec.hold_writer(false);
  const exec::RecorderStats st = rec.stop();
  CHECK(st.dropped == 7);
  CHECK(st.waits == 0);
  const record::RawLog log = record::read_rawlog(path);
  CHECK(log.header["policy"] == "realtime");
  REQUIRE(log.imu.size() == SessionRecorder::kImuSlots);  // the first ones, in order
  CHECK(log.imu.front().t_us == 0);
  CHECK(log.imu.back().t_us == static_cast<hal::Micros>(SessionRecorder::kImuSlots - 1));
  CHECK(log.valves.size() == 1);
  CHECK(log.end.dropped == 7);
  CHECK(log.end.written == SessionRecorder::kImuSlots + 1);
}

TEST_CASE("session recorder: records keep the order they were queued in across kinds", "[executive][record]") {
  const std::string path = scratch("order.rawlog");
  FakeHardware hw;
  FakeListener vehicle;
  vehicle.events.reserve(4096);
  {
    SessionRecorder rec(hw, path, {{"kind", "sensors"}}, RecordPolicy::Lossless);
    rec.set_listener(&vehicle);
    for (int ms = 1; ms <= 2000; ++ms) {  // one thread, as in lockstep: IMU, valves, IR interleaved
      hw.now = ms * 1000;
      if (ms % 10 == 0) hw.listener->on_imu(imu_at(ms * 1000));
      if (ms % 3 == 0) rec.set_valves({ms, static_cast<std::uint16_t>(ms & 0x0FFF)});
      if (ms % 250 == 0) hw.listener->on_ir({ms * 1000, 1});
    }
    rec.stop();
  }
  // Walk the file's records in file order: their onboard times never go back, whatever the kind.
  const record::RawLog log = record::read_rawlog(path);
  CHECK(log.imu.size() == 200);
  CHECK(log.valves.size() == 666);
  CHECK(log.ir.size() == 8);
  std::ifstream in(path, std::ios::binary);
  const std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto le = [&](std::size_t at, int n) {
    std::uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | b[at + static_cast<std::size_t>(i)];
    return v;
  };
  std::size_t p = 16 + le(8, 4);
  std::int64_t last = 0;
  std::size_t records = 0;
  while (p + 8 <= b.size() && le(p, 2) != 6) {
    const auto t = static_cast<std::int64_t>(le(p + 8, 8));  // every kind starts with its i64 time stamp
    REQUIRE(t >= last);
    last = t;
    ++records;
    p += 8 + le(p + 2, 2);
  }
  CHECK(records == 874);
}

TEST_CASE("session recorder: the producer side allocates nothing", "[executive][record][alloc]") {
  const std::string path = scratch("alloc.rawlog");
  FakeHardware hw;
  FakeListener vehicle;
  vehicle.events.reserve(8192);
  hal::TofFrame frame;
  frame.valid[0][0] = 0x0F;
  hal::RadioPacket packet;
  for (RecordPolicy policy : {RecordPolicy::Lossless, RecordPolicy::Realtime}) {
    vehicle.events.clear();
    hw.calls.clear();
    SessionRecorder rec(hw, path, {{"kind", "sensors"}}, policy);
    rec.set_listener(&vehicle);
    std::size_t allocations = 0;
    {
      // The producer side is the calling thread (the flight tasks'): the writer thread may open
      // its file and stdio buffers (under ASan the sanitizer's hook sees those), not this one.
      test::ThreadAllocGuard g;
      for (int k = 0; k < 1000; ++k) {
        hw.now = k * 1000;
        hw.listener->on_imu(imu_at(k * 1000));
        rec.set_valves({k, static_cast<std::uint16_t>(k & 0xFF)});
        if (k % 20 == 0) {
          frame.flash_t_us = k * 1000;
          hw.listener->on_ir({k * 1000, 1});
          hw.listener->on_tof(frame);
        }
        rec.request_ir_flash();
        rec.radio_send(packet);
        hw.listener->on_radio(packet);
        (void)rec.now_us();
      }
      allocations = g.allocations();
    }
    CHECK(allocations == 0);
    const exec::RecorderStats st = rec.stop();
    CHECK(st.dropped == 0);
    CHECK(st.imu == 1000);
    CHECK(st.tof == 50);
  }
}

TEST_CASE("session recorder: a write error is reported by stop(), naming the file", "[executive][record]") {
  FakeHardware hw;
  FakeListener vehicle;
  vehicle.events.reserve(4096);
  SessionRecorder rec(hw, "/dev/full", {{"kind", "sensors"}}, RecordPolicy::Lossless);
  rec.set_listener(&vehicle);
  for (int k = 0; k < 3000; ++k) hw.listener->on_imu(imu_at(k));  // more than the stdio buffer: writes fail
  CHECK(vehicle.events.size() == 3000);  // the flight goes on, never blocked by a dead disk
  CHECK_THROWS_WITH(rec.stop(), Catch::StartsWith("/dev/full: write failed at byte ") && Catch::Contains("No space"));
  CHECK(rec.dropped() > 0);
}
