// Raw session logs, format spheres-rawlog/1: the writer and the checking reader. The byte layout
// is specified in RAWLOG.md next to this file; apps/read_rawlog.py reads the same bytes
// independently.
#include "spheres/record/rawlog.hpp"

#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "spheres/util/output_file.hpp"

namespace spheres::record {
namespace {

constexpr char kMagic[8] = {'S', 'P', 'H', 'R', 'L', 'O', 'G', '\n'};
constexpr std::size_t kRecordHeader = 8;  // u16 type, u16 length, u32 CRC-32
constexpr std::size_t kImuPayload = 8 + 6 * 8 + 1;
constexpr std::size_t kIrPayload = 8 + 1;
constexpr std::size_t kTofFixed = 8 + 2;
constexpr std::size_t kReception = 3 + 8;
constexpr std::size_t kValvePayload = 8 + 8 + 2;
constexpr std::size_t kTruthPayload = 8 + 13 * 8;
constexpr std::size_t kEndPayload = 8 + 8;

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1U) ? 0xEDB88320U ^ (c >> 1) : c >> 1;
    t[n] = c;
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

// ---- little-endian encoding -------------------------------------------------------------------

void put_u8(std::vector<std::uint8_t>& b, std::uint8_t v) { b.push_back(v); }
void put_u16(std::vector<std::uint8_t>& b, std::uint16_t v) {
  b.push_back(static_cast<std::uint8_t>(v & 0xFFU));
  b.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put_u32(std::vector<std::uint8_t>& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFU));
}
void put_u64(std::vector<std::uint8_t>& b, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFU));
}
void put_i64(std::vector<std::uint8_t>& b, std::int64_t v) { put_u64(b, static_cast<std::uint64_t>(v)); }
void put_f64(std::vector<std::uint8_t>& b, double d) {
  std::uint64_t u = 0;
  static_assert(sizeof u == sizeof d);
  std::memcpy(&u, &d, sizeof u);
  put_u64(b, u);
}

std::uint64_t get_le(const std::uint8_t* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::uint16_t get_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(get_le(p, 2)); }
std::uint32_t get_u32(const std::uint8_t* p) { return static_cast<std::uint32_t>(get_le(p, 4)); }
std::uint64_t get_u64(const std::uint8_t* p) { return get_le(p, 8); }
std::int64_t get_i64(const std::uint8_t* p) { return static_cast<std::int64_t>(get_u64(p)); }
double get_f64(const std::uint8_t* p) {
  const std::uint64_t u = get_u64(p);
  double d = 0.0;
  std::memcpy(&d, &u, sizeof d);
  return d;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

nlohmann::json file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (path.empty() || !in) return nullptr;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

const char* type_name(RecordType t) {
  switch (t) {
    case RecordType::Imu: return "IMU";
    case RecordType::Ir: return "IR";
    case RecordType::Tof: return "ToF";
    case RecordType::Valve: return "valve";
    case RecordType::Truth: return "truth";
    case RecordType::End: return "End";
  }
  return "?";
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::uint32_t c = crc ^ 0xFFFFFFFFU;
  for (std::size_t i = 0; i < size; ++i) c = kCrcTable[(c ^ p[i]) & 0xFFU] ^ (c >> 8);
  return c ^ 0xFFFFFFFFU;
}

RawLogError::RawLogError(const std::string& file, std::uint64_t offset, const std::string& what)
    : config::ConfigError(config::Location{file, 0, 0}, "", "record at byte " + std::to_string(offset) + ": " + what),
      offset_(offset) {}

hal::TofFrame to_frame(const TofRecord& r) {
  hal::TofFrame f;
  f.flash_t_us = r.flash_t_us;
  for (const Reception& x : r.receptions) {
    f.tof[x.tx][x.face][x.rx] = x.tof;
    f.valid[x.tx][x.face] = static_cast<std::uint8_t>(f.valid[x.tx][x.face] | (1U << x.rx));
  }
  return f;
}

nlohmann::json session_header(const SessionInfo& info) {
  nlohmann::json h = nlohmann::json::object();
  h["format"] = kFormat;
  h["kind"] = info.kind;
  h["sphere"] = info.sphere;
  h["seed"] = info.seed ? nlohmann::json(*info.seed) : nlohmann::json(nullptr);
  h["table"] = info.table;
  if (info.vehicle)
    h["vehicle"] = {{"name", info.vehicle->name}, {"source", info.vehicle->source},
                    {"yaml", file_text(info.vehicle->source)}};
  else
    h["vehicle"] = nullptr;
  if (info.testbed)
    h["testbed"] = {{"name", info.testbed->name}, {"source", info.testbed->source},
                    {"yaml", file_text(info.testbed->source)}};
  else
    h["testbed"] = nullptr;
  if (info.true_testbed) h["true_testbed"] = {{"name", info.true_testbed->name}, {"source", info.true_testbed->source}};
  h["bias_table"] = info.bias_table;
  h["pads_global_rate_hz"] = info.pads_global_rate_hz;
  if (info.imu_rate_hz) h["imu_rate_hz"] = *info.imu_rate_hz;
  h["air_temperature_c"] = info.air_temperature_c ? nlohmann::json(*info.air_temperature_c) : nlohmann::json(nullptr);
  h["recorder"] = info.recorder;
  h["created_utc"] = utc_now();
  return h;
}

// ---- writer ----------------------------------------------------------------------------------

namespace {

[[noreturn]] void write_failed(const std::string& path, std::uint64_t offset, const char* what, int err) {
  throw std::runtime_error(path + ": " + what + " at byte " + std::to_string(offset) + ": " +
                           (err ? std::strerror(err) : "I/O error"));
}

}  // namespace

RawLogWriter::RawLogWriter(const std::string& path, nlohmann::json header) : path_(path) {
  if (!header.is_object()) throw std::invalid_argument(path + ": a raw log header must be a JSON object");
  header["format"] = kFormat;
  const std::string text = header.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (text.size() > std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument(path + ": raw log header too long");
  file_ = util::open_replacing(path);  // never through a planted symlink
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 16);
  std::vector<std::uint8_t> b(std::begin(kMagic), std::end(kMagic));
  put_u32(b, static_cast<std::uint32_t>(text.size()));
  b.insert(b.end(), text.begin(), text.end());
  put_u32(b, crc32(text.data(), text.size()));
  errno = 0;
  if (std::fwrite(b.data(), 1, b.size(), file_) != b.size()) {
    const int err = errno;
    std::fclose(file_);
    file_ = nullptr;
    write_failed(path_, 0, "write failed", err);
  }
  bytes_ = b.size();
  buf_.reserve(kTofFixed + static_cast<std::size_t>(hal::kTransmitters * hal::kFaces * hal::kReceiversPerFace) * kReception);
}

RawLogWriter::~RawLogWriter() {
  if (!file_) return;
  try {
    close(0);
  } catch (...) {  // never throws; a caller that cares calls close() itself
  }
}

void RawLogWriter::put(RecordType type, const std::vector<std::uint8_t>& payload) {
  if (!file_) throw std::logic_error(path_ + ": write after close");
  std::uint8_t head[kRecordHeader];
  const auto t = static_cast<std::uint16_t>(type);
  const auto n = static_cast<std::uint16_t>(payload.size());
  const std::uint32_t crc = crc32(payload.data(), payload.size());
  head[0] = static_cast<std::uint8_t>(t & 0xFFU);
  head[1] = static_cast<std::uint8_t>(t >> 8);
  head[2] = static_cast<std::uint8_t>(n & 0xFFU);
  head[3] = static_cast<std::uint8_t>(n >> 8);
  for (int i = 0; i < 4; ++i) head[4 + i] = static_cast<std::uint8_t>((crc >> (8 * i)) & 0xFFU);
  errno = 0;
  if (std::fwrite(head, 1, sizeof head, file_) != sizeof head ||
      std::fwrite(payload.data(), 1, payload.size(), file_) != payload.size())
    write_failed(path_, bytes_, "write failed", errno);
  bytes_ += sizeof head + payload.size();
  if (type != RecordType::End) ++records_;
}

void RawLogWriter::write(const hal::ImuSample& s) {
  buf_.clear();
  put_i64(buf_, s.t_us);
  for (double a : s.accel) put_f64(buf_, a);
  for (double g : s.gyro) put_f64(buf_, g);
  put_u8(buf_, s.gyro_saturated);
  put(RecordType::Imu, buf_);
}

void RawLogWriter::write(const hal::IrEvent& e) {
  buf_.clear();
  put_i64(buf_, e.t_us);
  put_u8(buf_, static_cast<std::uint8_t>(e.source));
  put(RecordType::Ir, buf_);
}

void RawLogWriter::write(const hal::TofFrame& f) {
  buf_.clear();
  put_i64(buf_, f.flash_t_us);
  put_u16(buf_, 0);  // the count, filled in below
  std::uint16_t n = 0;
  for (int tx = 0; tx < hal::kTransmitters; ++tx)
    for (int face = 0; face < hal::kFaces; ++face)
      for (int rx = 0; rx < hal::kReceiversPerFace; ++rx) {
        if (!f.is_valid(tx, face, rx)) continue;
        put_u8(buf_, static_cast<std::uint8_t>(tx));
        put_u8(buf_, static_cast<std::uint8_t>(face));
        put_u8(buf_, static_cast<std::uint8_t>(rx));
        put_f64(buf_, f.tof[static_cast<std::size_t>(tx)][static_cast<std::size_t>(face)][static_cast<std::size_t>(rx)]);
        ++n;
      }
  buf_[8] = static_cast<std::uint8_t>(n & 0xFFU);
  buf_[9] = static_cast<std::uint8_t>(n >> 8);
  put(RecordType::Tof, buf_);
}

void RawLogWriter::write(const ValveRecord& v) {
  buf_.clear();
  put_i64(buf_, v.issued_us);
  put_i64(buf_, v.command.at_ms);
  put_u16(buf_, v.command.open_mask);
  put(RecordType::Valve, buf_);
}

void RawLogWriter::write(const TruthRecord& t) {
  buf_.clear();
  put_i64(buf_, t.t_us);
  for (double x : t.state) put_f64(buf_, x);
  put(RecordType::Truth, buf_);
}

void RawLogWriter::close(std::uint64_t dropped) {
  if (!file_) return;
  buf_.clear();
  put_u64(buf_, records_);
  put_u64(buf_, dropped);
  try {
    put(RecordType::End, buf_);
  } catch (...) {
    std::fclose(file_);
    file_ = nullptr;
    throw;
  }
  errno = 0;
  const bool flushed = std::fflush(file_) == 0 && !std::ferror(file_);
  const int err = errno;
  const bool closed = std::fclose(file_) == 0;
  const int close_err = errno;
  file_ = nullptr;
  if (!flushed) write_failed(path_, bytes_, "flush failed", err);
  if (!closed) write_failed(path_, bytes_, "close failed", close_err);
}

// ---- reader ----------------------------------------------------------------------------------

namespace {
[[noreturn]] void throw_at(const std::string& path, std::uint64_t offset, const std::string& what) {
  throw RawLogError(path, offset, what);
}
}  // namespace

RawLog read_rawlog(const std::string& path) {
  RawLog log;
  log.path = path;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RawLogError(path, 0, std::string("cannot open the file: ") + std::strerror(errno));
  const std::vector<std::uint8_t> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw RawLogError(path, 0, "cannot read the file");
  const std::size_t size = data.size();
  auto fail = [&path](std::uint64_t offset, const std::string& what) { throw_at(path, offset, what); };

  if (size < sizeof kMagic || std::memcmp(data.data(), kMagic, sizeof kMagic) != 0)
    fail(0, "bad magic: not a spheres raw log (expected \"SPHRLOG\\n\")");
  if (size < sizeof kMagic + 4) fail(8, "header length past end of file (truncated)");
  const std::uint32_t hlen = get_u32(&data[8]);
  if (static_cast<std::uint64_t>(hlen) + 16 > size)
    fail(8, "header length " + std::to_string(hlen) + " past end of file (truncated)");
  const std::size_t hstart = 12;
  const std::uint32_t hcrc = get_u32(&data[hstart + hlen]);
  if (crc32(&data[hstart], hlen) != hcrc) fail(hstart + hlen, "header CRC mismatch (corrupt)");
  try {
    log.header = nlohmann::json::parse(data.begin() + static_cast<std::ptrdiff_t>(hstart),
                                       data.begin() + static_cast<std::ptrdiff_t>(hstart + hlen));
  } catch (const nlohmann::json::exception& e) {
    fail(hstart, std::string("header is not JSON: ") + e.what());
  }
  if (!log.header.is_object()) fail(hstart, "header is not a JSON object");
  if (!log.header.contains("format")) fail(hstart, "header has no \"format\"");
  const nlohmann::json& fmt = log.header["format"];
  if (!fmt.is_string() || fmt.get<std::string>() != kFormat)
    fail(hstart, "header format " + fmt.dump() + ", expected \"" + std::string(kFormat) + "\"");

  constexpr std::int64_t kNone = std::numeric_limits<std::int64_t>::min();
  std::int64_t last_imu = kNone, last_ir = kNone, last_tof = kNone, last_valve = kNone, last_truth = kNone;
  auto in_order = [&](std::uint64_t at, const char* kind, std::int64_t t, std::int64_t& last) {
    if (last != kNone && t < last)
      fail(at, std::string(kind) + " time " + std::to_string(t) + " us before the previous one (" +
                   std::to_string(last) + " us): time went backwards");
    last = t;
  };
  std::uint64_t count = 0;
  bool ended = false;
  std::size_t at = hstart + hlen + 4;
  while (at < size) {
    if (ended) fail(at, std::to_string(size - at) + " bytes of data after the End record");
    if (size - at < kRecordHeader) fail(at, "record header past end of file (truncated)");
    const std::uint16_t type = get_u16(&data[at]);
    const std::uint16_t len = get_u16(&data[at + 2]);
    const std::uint32_t crc = get_u32(&data[at + 4]);
    if (size - at - kRecordHeader < len)
      fail(at, "record length " + std::to_string(len) + " past end of file (truncated)");
    const std::uint8_t* p = data.data() + at + kRecordHeader;
    if (crc32(p, len) != crc) fail(at, "CRC mismatch (corrupt)");
    auto expect_len = [&](RecordType t, std::size_t want) {
      if (len != want)
        fail(at, std::string(type_name(t)) + " record of " + std::to_string(len) + " bytes, expected " +
                     std::to_string(want));
    };
    switch (static_cast<RecordType>(type)) {
      case RecordType::Imu: {
        expect_len(RecordType::Imu, kImuPayload);
        hal::ImuSample s;
        s.t_us = get_i64(p);
        for (std::size_t i = 0; i < 3; ++i) s.accel[i] = get_f64(p + 8 + 8 * i);
        for (std::size_t i = 0; i < 3; ++i) s.gyro[i] = get_f64(p + 32 + 8 * i);
        s.gyro_saturated = p[56];
        if (s.gyro_saturated > 7) fail(at, "IMU gyro_saturated " + std::to_string(s.gyro_saturated) + " has bits beyond the 3 gyros");
        in_order(at, "IMU", s.t_us, last_imu);
        log.imu.push_back(s);
        break;
      }
      case RecordType::Ir: {
        expect_len(RecordType::Ir, kIrPayload);
        hal::IrEvent e;
        e.t_us = get_i64(p);
        e.source = static_cast<std::int8_t>(p[8]);
        if (e.source < 0 || e.source > hal::kMaxSpheres)
          fail(at, "IR source " + std::to_string(e.source) + " out of range 0.." + std::to_string(hal::kMaxSpheres));
        in_order(at, "IR", e.t_us, last_ir);
        log.ir.push_back(e);
        break;
      }
      case RecordType::Tof: {
        if (len < kTofFixed) expect_len(RecordType::Tof, kTofFixed);
        const std::uint16_t n = get_u16(p + 8);
        expect_len(RecordType::Tof, kTofFixed + kReception * n);
        TofRecord r;
        r.flash_t_us = get_i64(p);
        r.receptions.resize(n);
        for (std::size_t k = 0; k < n; ++k) {
          const std::uint8_t* q = p + kTofFixed + kReception * k;
          Reception& x = r.receptions[k];
          x.tx = q[0];
          x.face = q[1];
          x.rx = q[2];
          x.tof = get_f64(q + 3);
          const std::string which = "ToF reception " + std::to_string(k) + ": ";
          if (x.tx >= hal::kTransmitters)
            fail(at, which + "transmitter " + std::to_string(x.tx) + " out of range 0.." + std::to_string(hal::kTransmitters - 1));
          if (x.face >= hal::kFaces)
            fail(at, which + "face " + std::to_string(x.face) + " out of range 0.." + std::to_string(hal::kFaces - 1));
          if (x.rx >= hal::kReceiversPerFace)
            fail(at, which + "receiver " + std::to_string(x.rx) + " out of range 0.." +
                         std::to_string(hal::kReceiversPerFace - 1));
        }
        in_order(at, "ToF", r.flash_t_us, last_tof);
        log.tof.push_back(std::move(r));
        break;
      }
      case RecordType::Valve: {
        expect_len(RecordType::Valve, kValvePayload);
        ValveRecord v;
        v.issued_us = get_i64(p);
        v.command.at_ms = get_i64(p + 8);
        v.command.open_mask = get_u16(p + 16);
        if (v.command.open_mask >> hal::kThrusters)
          fail(at, "valve open_mask " + std::to_string(v.command.open_mask) + " has bits beyond the 12 thrusters");
        in_order(at, "valve", v.issued_us, last_valve);
        log.valves.push_back(v);
        break;
      }
      case RecordType::Truth: {
        expect_len(RecordType::Truth, kTruthPayload);
        TruthRecord t;
        t.t_us = get_i64(p);
        for (std::size_t i = 0; i < t.state.size(); ++i) t.state[i] = get_f64(p + 8 + 8 * i);
        in_order(at, "truth", t.t_us, last_truth);
        log.truth.push_back(t);
        break;
      }
      case RecordType::End: {
        expect_len(RecordType::End, kEndPayload);
        log.end.written = get_u64(p);
        log.end.dropped = get_u64(p + 8);
        if (log.end.written != count)
          fail(at, "End record counts " + std::to_string(log.end.written) + " records, the file holds " +
                       std::to_string(count));
        ended = true;
        break;
      }
      default:
        fail(at, "unknown record type " + std::to_string(type));
    }
    if (!ended) ++count;
    at += kRecordHeader + len;
  }
  if (!ended) fail(size, "no End record: the log was cut short");
  return log;
}

}  // namespace spheres::record
