// Raw session logs (src/core/RAWLOG.md, format spheres-rawlog/1): every record kind survives a
// write and read bit for bit, the bytes are laid out as the format says, and every kind of damage
// is refused with a RawLogError naming the file and the byte offset of the bad record.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "spheres/record/rawlog.hpp"
#include "../support/scratch.hpp"

using namespace spheres;
using record::RawLogError;

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

fs::path scratch_dir() {
  const fs::path d = ::spheres::test::scratch_root("spheres-rawlog");
  fs::create_directories(d);
  return d;
}
std::string scratch(const std::string& name) { return (scratch_dir() / name).string(); }

Bytes read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void write_bytes(const std::string& path, const Bytes& b) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}
std::uint64_t le(const Bytes& b, std::size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | b[at + static_cast<std::size_t>(i)];
  return v;
}
void put_le(Bytes& b, std::size_t at, std::uint64_t v, int n) {
  for (int i = 0; i < n; ++i) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
}
std::uint64_t bits(double d) {
  std::uint64_t u = 0;
  std::memcpy(&u, &d, sizeof u);
  return u;
}

/// The record offsets of a file, found by walking its length fields (the test's own reading of
/// the layout: magic 8, header length 4, header, CRC 4, then 8-byte record headers).
std::vector<std::size_t> record_offsets(const Bytes& b) {
  std::vector<std::size_t> at;
  std::size_t p = 16 + le(b, 8, 4);
  while (p + 8 <= b.size()) {
    at.push_back(p);
    p += 8 + le(b, p + 2, 2);
  }
  return at;
}
/// After editing a payload: its record's CRC made right again, so only the edit is wrong.
void fix_crc(Bytes& b, std::size_t rec) {
  const std::size_t n = le(b, rec + 2, 2);
  put_le(b, rec + 4, record::crc32(&b[rec + 8], n), 4);
}

/// RawLogError from reading `b` as a file: its offset, and the message's location prefix checked.
std::uint64_t error_offset(const Bytes& b, const std::string& name, std::string* message = nullptr) {
  const std::string path = scratch(name);
  write_bytes(path, b);
  try {
    record::read_rawlog(path);
  } catch (const RawLogError& e) {
    const std::string what = e.what();
    INFO(what);
    CHECK(what.rfind(path + ": record at byte " + std::to_string(e.offset()) + ": ", 0) == 0);
    if (message) *message = what;
    return e.offset();
  }
  FAIL("no RawLogError for " << name);
  return 0;
}

hal::TofFrame frame_with(hal::Micros t, std::initializer_list<std::array<int, 3>> receptions) {
  hal::TofFrame f;
  f.flash_t_us = t;
  double tof = 1e-3;
  for (const auto& r : receptions) {
    f.tof[static_cast<std::size_t>(r[0])][static_cast<std::size_t>(r[1])][static_cast<std::size_t>(r[2])] = tof;
    f.valid[static_cast<std::size_t>(r[0])][static_cast<std::size_t>(r[1])] |= static_cast<std::uint8_t>(1U << r[2]);
    tof *= 2.5;
  }
  return f;
}

/// A small valid sensor log: IMU, IR, ToF (3 receptions), valve, IMU; End with 0 dropped.
std::string sample_log(const std::string& name) {
  const std::string path = scratch(name);
  record::RawLogWriter w(path, {{"kind", "sensors"}, {"sphere", 2}});
  hal::ImuSample s;
  s.t_us = 10000;
  s.accel = {0.1, -0.2, 0.3};
  s.gyro = {0.01, 0.02, -0.03};
  w.write(s);
  w.write(hal::IrEvent{20000, 1});
  w.write(frame_with(20000, {{0, 0, 0}, {4, 2, 1}, {7, 5, 3}}));
  w.write(record::ValveRecord{21000, {22, 0x0801}});
  s.t_us = 30000;
  w.write(s);
  w.close(0);
  return path;
}

}  // namespace

TEST_CASE("raw log CRC-32 is zlib's (check value of \"123456789\")", "[core][rawlog]") {
  const char* check = "123456789";
  REQUIRE(record::crc32(check, 9) == 0xCBF43926U);  // the CRC-32 catalogue's check value
  REQUIRE(record::crc32("", 0) == 0U);
  // Continuing a CRC over a split buffer gives the CRC of the whole.
  REQUIRE(record::crc32(check + 4, 5, record::crc32(check, 4)) == 0xCBF43926U);
}

TEST_CASE("raw log round trip: every record kind comes back bit for bit, extremes included", "[core][rawlog]") {
  const std::string path = scratch("roundtrip.rawlog");
  constexpr double kMax = std::numeric_limits<double>::max();
  constexpr double kTiny = std::numeric_limits<double>::denorm_min();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  constexpr std::int64_t kLow = std::numeric_limits<std::int64_t>::min();
  constexpr std::int64_t kHigh = std::numeric_limits<std::int64_t>::max();

  hal::ImuSample a;
  a.t_us = kLow;
  a.accel = {kMax, -kMax, -0.0};
  a.gyro = {kTiny, std::numeric_limits<double>::min(), -kInf};
  a.gyro_saturated = 0x05;
  hal::ImuSample b;
  b.t_us = kHigh;
  b.accel = {1.0 / 3.0, -2.5e-300, 0.0};
  b.gyro = {kInf, 6.02214076e23, -1e-310};
  b.gyro_saturated = 0;
  const hal::TofFrame full = [] {
    hal::TofFrame f;
    f.flash_t_us = -5;
    for (std::size_t t = 0; t < hal::kTransmitters; ++t)
      for (std::size_t k = 0; k < hal::kFaces; ++k) {
        f.valid[t][k] = 0x0F;
        for (std::size_t r = 0; r < hal::kReceiversPerFace; ++r) f.tof[t][k][r] = 1e-4 * static_cast<double>(t * 100 + k * 10 + r);
      }
    f.tof[7][5][3] = kMax;
    return f;
  }();
  const hal::TofFrame empty = frame_with(kHigh, {});
  const hal::TofFrame some = frame_with(kHigh, {{7, 5, 3}, {0, 0, 0}, {3, 1, 2}});
  record::TruthRecord truth;
  truth.t_us = 10000;
  for (std::size_t i = 0; i < truth.state.size(); ++i) truth.state[i] = (i % 2 ? -1.0 : 1.0) * std::pow(10.0, static_cast<double>(i) * 23.0 - 150.0);
  truth.state[12] = -0.0;

  {
    record::RawLogWriter w(path, {{"kind", "sensors"}, {"note", "π ≈ 3.14159"}, {"format", "overwritten"}});
    w.write(a);
    w.write(b);
    w.write(hal::IrEvent{kLow, 0});
    w.write(hal::IrEvent{kHigh, 3});
    w.write(full);
    w.write(empty);
    w.write(some);
    w.write(record::ValveRecord{kLow, {kHigh, 0x0FFF}});
    w.write(record::ValveRecord{kHigh, {kLow, 0}});
    w.write(truth);
    REQUIRE(w.records() == 10);
    w.close(123456789012345ULL);
  }
  const record::RawLog log = record::read_rawlog(path);
  CHECK(log.header["format"] == "spheres-rawlog/1");
  CHECK(log.header["note"] == "π ≈ 3.14159");
  CHECK(log.header["kind"] == "sensors");
  REQUIRE(log.imu.size() == 2);
  const hal::ImuSample* want[] = {&a, &b};
  for (std::size_t k = 0; k < 2; ++k) {
    CHECK(log.imu[k].t_us == want[k]->t_us);
    for (std::size_t i = 0; i < 3; ++i) {
      CHECK(bits(log.imu[k].accel[i]) == bits(want[k]->accel[i]));
      CHECK(bits(log.imu[k].gyro[i]) == bits(want[k]->gyro[i]));
    }
    CHECK(log.imu[k].gyro_saturated == want[k]->gyro_saturated);
  }
  REQUIRE(log.ir.size() == 2);
  CHECK(log.ir[0].t_us == kLow);
  CHECK(log.ir[0].source == 0);
  CHECK(log.ir[1].t_us == kHigh);
  CHECK(log.ir[1].source == 3);
  REQUIRE(log.tof.size() == 3);
  CHECK(log.tof[0].flash_t_us == -5);
  CHECK(log.tof[0].receptions.size() == 192);  // 8 transmitters × 6 faces × 4 receivers
  CHECK(log.tof[1].receptions.empty());
  REQUIRE(log.tof[2].receptions.size() == 3);
  // Receptions come in transmitter, face, receiver order whatever order they were set in.
  CHECK((log.tof[2].receptions[0].tx == 0 && log.tof[2].receptions[0].face == 0 && log.tof[2].receptions[0].rx == 0));
  CHECK((log.tof[2].receptions[1].tx == 3 && log.tof[2].receptions[1].face == 1 && log.tof[2].receptions[1].rx == 2));
  CHECK((log.tof[2].receptions[2].tx == 7 && log.tof[2].receptions[2].face == 5 && log.tof[2].receptions[2].rx == 3));
  for (const auto* pair : {&full, &some}) {
    const hal::TofFrame back = record::to_frame(log.tof[pair == &full ? 0 : 2]);
    CHECK(back.flash_t_us == pair->flash_t_us);
    CHECK(back.valid == pair->valid);
    for (std::size_t t = 0; t < hal::kTransmitters; ++t)
      for (std::size_t k = 0; k < hal::kFaces; ++k)
        for (std::size_t r = 0; r < hal::kReceiversPerFace; ++r)
          if (pair->is_valid(static_cast<int>(t), static_cast<int>(k), static_cast<int>(r)))
            CHECK(bits(back.tof[t][k][r]) == bits(pair->tof[t][k][r]));
  }
  REQUIRE(log.valves.size() == 2);
  CHECK(log.valves[0].issued_us == kLow);
  CHECK(log.valves[0].command.at_ms == kHigh);
  CHECK(log.valves[0].command.open_mask == 0x0FFF);
  CHECK(log.valves[1].issued_us == kHigh);
  CHECK(log.valves[1].command.at_ms == kLow);
  CHECK(log.valves[1].command.open_mask == 0);
  REQUIRE(log.truth.size() == 1);
  CHECK(log.truth[0].t_us == 10000);
  for (std::size_t i = 0; i < 13; ++i) CHECK(bits(log.truth[0].state[i]) == bits(truth.state[i]));
  CHECK(log.end.written == 10);
  CHECK(log.end.dropped == 123456789012345ULL);
}

TEST_CASE("raw log bytes: magic, header length, JSON header, CRC, then type, length, CRC, payload", "[core][rawlog]") {
  const std::string path = scratch("layout.rawlog");
  {
    record::RawLogWriter w(path, {{"kind", "truth"}});
    w.write(hal::IrEvent{0x0102030405060708LL, 2});
    w.write(record::ValveRecord{-2, {3, 0x0A05}});
    w.close(7);
  }
  const Bytes b = read_bytes(path);
  REQUIRE(b.size() > 16);
  CHECK(std::string(b.begin(), b.begin() + 8) == "SPHRLOG\n");
  const std::size_t hlen = le(b, 8, 4);
  const std::string header(b.begin() + 12, b.begin() + 12 + static_cast<std::ptrdiff_t>(hlen));
  CHECK(nlohmann::json::parse(header) == nlohmann::json({{"format", "spheres-rawlog/1"}, {"kind", "truth"}}));
  CHECK(le(b, 12 + hlen, 4) == record::crc32(header.data(), header.size()));
  std::size_t p = 16 + hlen;
  // IR: type 2, 9 bytes: i64 t_us little-endian, i8 source.
  const Bytes ir = {0x02, 0x00, 0x09, 0x00};
  CHECK(Bytes(b.begin() + static_cast<std::ptrdiff_t>(p), b.begin() + static_cast<std::ptrdiff_t>(p + 4)) == ir);
  const Bytes ir_payload = {0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01, 0x02};
  CHECK(Bytes(b.begin() + static_cast<std::ptrdiff_t>(p + 8), b.begin() + static_cast<std::ptrdiff_t>(p + 17)) == ir_payload);
  CHECK(le(b, p + 4, 4) == record::crc32(ir_payload.data(), ir_payload.size()));
  p += 17;
  // Valve: type 4, 18 bytes: i64 issued_us (two's complement), i64 at_ms, u16 mask.
  CHECK(le(b, p, 2) == 4);
  CHECK(le(b, p + 2, 2) == 18);
  CHECK(le(b, p + 8, 8) == 0xFFFFFFFFFFFFFFFEULL);
  CHECK(le(b, p + 16, 8) == 3);
  CHECK(le(b, p + 24, 2) == 0x0A05);
  p += 26;
  // End: type 6, 16 bytes: u64 records before it, u64 dropped; nothing after it.
  CHECK(le(b, p, 2) == 6);
  CHECK(le(b, p + 2, 2) == 16);
  CHECK(le(b, p + 8, 8) == 2);
  CHECK(le(b, p + 16, 8) == 7);
  CHECK(b.size() == p + 24);
}

TEST_CASE("raw log reader refuses damaged files, naming the file and the byte offset", "[core][rawlog]") {
  const Bytes good = read_bytes(sample_log("good.rawlog"));
  REQUIRE(record::read_rawlog(scratch("good.rawlog")).imu.size() == 2);
  const std::vector<std::size_t> rec = record_offsets(good);
  REQUIRE(rec.size() == 6);  // IMU, IR, ToF, valve, IMU, End
  const std::size_t hlen = le(good, 8, 4);
  std::string msg;

  SECTION("missing file") {
    const std::string path = scratch("does-not-exist.rawlog");
    try {
      record::read_rawlog(path);
      FAIL("read a file that does not exist");
    } catch (const RawLogError& e) {
      CHECK(e.offset() == 0);
      CHECK_THAT(e.what(), Catch::StartsWith(path + ": record at byte 0: ") && Catch::Contains("cannot open"));
    }
  }
  SECTION("bad magic") {
    Bytes b = good;
    b[3] = 'X';
    CHECK(error_offset(b, "magic.rawlog", &msg) == 0);
    CHECK_THAT(msg, Catch::Contains("magic"));
  }
  SECTION("header CRC mismatch") {
    Bytes b = good;
    b[14] ^= 0x01;
    CHECK(error_offset(b, "hcrc.rawlog", &msg) == 12 + hlen);
    CHECK_THAT(msg, Catch::Contains("CRC"));
  }
  SECTION("header that is not JSON, and a header of another format version") {
    for (const std::string& text : {std::string("{\"format\": \"spheres-rawlog/1\""), std::string("{\"format\": \"spheres-rawlog/2\"}"),
                                    std::string("{\"kind\": \"sensors\"}")}) {
      Bytes b(good.begin(), good.begin() + 8);
      b.resize(12);
      put_le(b, 8, text.size(), 4);
      b.insert(b.end(), text.begin(), text.end());
      b.resize(b.size() + 4);
      put_le(b, b.size() - 4, record::crc32(text.data(), text.size()), 4);
      b.insert(b.end(), good.begin() + static_cast<std::ptrdiff_t>(rec[0]), good.end());
      CHECK(error_offset(b, "header.rawlog", &msg) == 12);
      if (text.find("/2") != std::string::npos) CHECK_THAT(msg, Catch::Contains("\"spheres-rawlog/2\""));
      else if (text.find("kind") != std::string::npos) CHECK_THAT(msg, Catch::Contains("no \"format\""));
      else CHECK_THAT(msg, Catch::Contains("not JSON"));
    }
  }
  SECTION("header length past the end of the file") {
    Bytes b = good;
    put_le(b, 8, good.size(), 4);
    CHECK(error_offset(b, "hlen.rawlog", &msg) == 8);
    CHECK_THAT(msg, Catch::Contains("truncated"));
  }
  SECTION("record cut in the middle (truncated)") {
    const Bytes b(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(rec[2] + 20));
    CHECK(error_offset(b, "truncated.rawlog", &msg) == rec[2]);
    CHECK_THAT(msg, Catch::Contains("truncated"));
    const Bytes c(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(rec[3] + 5));  // inside a record header
    CHECK(error_offset(c, "truncated2.rawlog", &msg) == rec[3]);
    CHECK_THAT(msg, Catch::Contains("truncated"));
  }
  SECTION("payload byte flipped (corrupt)") {
    Bytes b = good;
    b[rec[3] + 8 + 9] ^= 0x40;
    CHECK(error_offset(b, "corrupt.rawlog", &msg) == rec[3]);
    CHECK_THAT(msg, Catch::Contains("CRC mismatch"));
  }
  SECTION("unknown record type") {
    Bytes b = good;
    put_le(b, rec[1], 99, 2);
    CHECK(error_offset(b, "type.rawlog", &msg) == rec[1]);
    CHECK_THAT(msg, Catch::Contains("unknown record type 99"));
  }
  SECTION("payload length wrong for its type") {
    Bytes b = good;
    put_le(b, rec[1], 1, 2);  // the IR record's 9 bytes called an IMU record
    CHECK(error_offset(b, "length.rawlog", &msg) == rec[1]);
    CHECK_THAT(msg, Catch::Contains("IMU record of 9 bytes, expected 57"));
    Bytes c = good;
    put_le(c, rec[2] + 8 + 8, 4, 2);  // ToF: 4 receptions announced, 3 present
    fix_crc(c, rec[2]);
    CHECK(error_offset(c, "length2.rawlog", &msg) == rec[2]);
    CHECK_THAT(msg, Catch::Contains("ToF record of 43 bytes, expected 54"));
  }
  SECTION("transmitter, face or receiver out of range") {
    // The ToF payload: i64 flash, u16 n, then 11-byte receptions (tx, face, rx, f64).
    const std::size_t second = rec[2] + 8 + 10 + 11;
    const std::pair<std::size_t, std::uint8_t> edits[] = {{second, 8}, {second + 1, 6}, {second + 2, 4}};
    const char* words[] = {"transmitter 8 out of range 0..7", "face 6 out of range 0..5", "receiver 4 out of range 0..3"};
    for (std::size_t k = 0; k < 3; ++k) {
      Bytes b = good;
      b[edits[k].first] = edits[k].second;
      fix_crc(b, rec[2]);
      CHECK(error_offset(b, "range.rawlog", &msg) == rec[2]);
      CHECK_THAT(msg, Catch::Contains("reception 1") && Catch::Contains(words[k]));
    }
  }
  SECTION("time going backwards within a kind") {
    Bytes b = good;
    put_le(b, rec[4] + 8, 9999, 8);  // the second IMU sample before the first (10000 us)
    fix_crc(b, rec[4]);
    CHECK(error_offset(b, "backwards.rawlog", &msg) == rec[4]);
    CHECK_THAT(msg, Catch::Contains("backwards"));
    // Equal stamps, and kinds interleaved out of each other's order, are fine: IMU at 10000 after IR at 20000.
    Bytes c = good;
    put_le(c, rec[4] + 8, 10000, 8);
    fix_crc(c, rec[4]);
    write_bytes(scratch("equal.rawlog"), c);
    CHECK(record::read_rawlog(scratch("equal.rawlog")).imu.size() == 2);
  }
  SECTION("no End record (cut short at a record boundary)") {
    const Bytes b(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(rec[5]));
    CHECK(error_offset(b, "noend.rawlog", &msg) == rec[5]);
    CHECK_THAT(msg, Catch::Contains("no End record"));
  }
  SECTION("data after the End record") {
    Bytes b = good;
    b.insert(b.end(), good.begin() + static_cast<std::ptrdiff_t>(rec[1]), good.begin() + static_cast<std::ptrdiff_t>(rec[2]));
    CHECK(error_offset(b, "after.rawlog", &msg) == good.size());
    CHECK_THAT(msg, Catch::Contains("after the End record"));
  }
  SECTION("End record whose count disagrees with the file") {
    Bytes b = good;
    put_le(b, rec[5] + 8, 4, 8);
    fix_crc(b, rec[5]);
    CHECK(error_offset(b, "count.rawlog", &msg) == rec[5]);
    CHECK_THAT(msg, Catch::Contains("End record counts 4 records, the file holds 5"));
  }
}

TEST_CASE("raw log writer: a failed write is an error naming the file, never silent", "[core][rawlog]") {
  CHECK_THROWS_WITH(record::RawLogWriter("/no/such/dir/x.rawlog", nlohmann::json::object()),
                    Catch::Contains("/no/such/dir/x.rawlog"));
  // /dev/full takes the open and refuses every byte (ENOSPC): past the stdio buffer a write fails,
  // and a small file fails when close() flushes it.
  auto big = [] {
    record::RawLogWriter w("/dev/full", {{"kind", "sensors"}});
    for (int i = 0; i < 2000; ++i) w.write(hal::ImuSample{});  // 130 kB, twice the buffer
    w.close(0);
  };
  CHECK_THROWS_WITH(big(), Catch::StartsWith("/dev/full: write failed at byte ") && Catch::Contains("No space"));
  auto small = [] {
    record::RawLogWriter w("/dev/full", {{"kind", "sensors"}});
    w.write(hal::ImuSample{});
    w.close(0);
  };
  CHECK_THROWS_WITH(small(), Catch::StartsWith("/dev/full: flush failed at byte ") && Catch::Contains("No space"));
}

TEST_CASE("raw log header: the session facts and the vehicle and testbed files' text", "[core][rawlog]") {
  const std::string vehicle_path = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/vehicles/flight.yaml";
  const VehicleModel v = load_vehicle(vehicle_path);
  Testbed tb;
  tb.name = "nominal";
  tb.source = "";  // no file: the text is null, the name and source stay
  Testbed truth_tb;
  truth_tb.name = "as built";
  truth_tb.source = "/somewhere/as_built.yaml";
  record::SessionInfo info;
  info.kind = "truth";
  info.sphere = 3;
  info.seed = 42;
  info.table = "t.yaml";
  info.vehicle = &v;
  info.testbed = &tb;
  info.true_testbed = &truth_tb;
  info.bias_table = "bias.yaml";
  info.pads_global_rate_hz = 2.0;
  info.air_temperature_c = 21.5;
  info.recorder = "sphere_sim";
  const nlohmann::json h = record::session_header(info);
  std::ifstream in(vehicle_path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(h["format"] == "spheres-rawlog/1");
  CHECK(h["kind"] == "truth");
  CHECK(h["sphere"] == 3);
  CHECK(h["seed"] == 42);
  CHECK(h["table"] == "t.yaml");
  CHECK(h["vehicle"]["source"] == vehicle_path);
  CHECK(h["vehicle"]["yaml"] == text);
  CHECK(h["testbed"]["name"] == "nominal");
  CHECK(h["testbed"]["yaml"].is_null());
  CHECK(h["true_testbed"] == nlohmann::json({{"name", "as built"}, {"source", "/somewhere/as_built.yaml"}}));
  CHECK(h["bias_table"] == "bias.yaml");
  CHECK(h["pads_global_rate_hz"] == 2.0);
  CHECK_FALSE(h.contains("imu_rate_hz"));
  CHECK(h["air_temperature_c"] == 21.5);
  CHECK(h["recorder"] == "sphere_sim");
  const std::string utc = h["created_utc"];
  CHECK(utc.size() == 20);
  CHECK(utc.back() == 'Z');
  info.true_testbed = nullptr;
  info.seed.reset();
  info.air_temperature_c.reset();
  const nlohmann::json s = record::session_header(info);
  CHECK_FALSE(s.contains("true_testbed"));
  CHECK(s["seed"].is_null());
  CHECK(s["air_temperature_c"].is_null());
}
