// spheres._core: the C++ side of the Python module (apps/python/spheres/__init__.py is the API).
// A run is sim::Simulation exactly as `sphere_sim run` flies it, in lockstep, with the GIL
// released; a table error becomes spheres.TableError with file, line, column and key path; a
// telemetry CSV becomes a numpy structured array typed by exec::telemetry_columns().
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <exception>
#include <fstream>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "simulation.hpp"
#include "spheres/config/overrides.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/executive/telemetry.hpp"
#include "table_check.hpp"
#include "vehicle_report.hpp"

namespace py = pybind11;
using namespace spheres;

namespace {

// A Python value as the YAML node a table would hold: bool, int, float, str (a string, written
// as if quoted), and lists, tuples and dicts of them.
YAML::Node to_yaml(const py::handle& v, const std::string& key_path) {
  if (py::isinstance<py::bool_>(v)) return YAML::Node(v.cast<bool>() ? "true" : "false");
  if (py::isinstance<py::int_>(v)) return YAML::Node(std::to_string(v.cast<long long>()));
  if (py::isinstance<py::float_>(v)) {
    const double x = v.cast<double>();
    if (!std::isfinite(x)) throw py::value_error("override " + key_path + ": a value must be finite");
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, x);  // shortest round trip, as Python's repr
    return YAML::Node(std::string(buf, r.ptr));
  }
  if (py::isinstance<py::str>(v)) {
    YAML::Node n(v.cast<std::string>());
    n.SetTag("!");  // a quoted scalar: never read as a number
    return n;
  }
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    YAML::Node n(YAML::NodeType::Sequence);
    for (const py::handle& e : v) n.push_back(to_yaml(e, key_path));
    return n;
  }
  if (py::isinstance<py::dict>(v)) {
    YAML::Node n(YAML::NodeType::Map);
    for (const auto& kv : v.cast<py::dict>()) n[py::str(kv.first).cast<std::string>()] = to_yaml(kv.second, key_path);
    return n;
  }
  throw py::type_error("override " + key_path + ": a value is a bool, int, float, str, list or dict, not " +
                       py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>());
}

std::vector<config::Override> to_overrides(const std::optional<py::dict>& overrides) {
  std::vector<config::Override> out;
  if (!overrides) return out;
  for (const auto& kv : *overrides) {
    if (!py::isinstance<py::str>(kv.first)) throw py::type_error("overrides: every key is a key path (str)");
    const std::string key = kv.first.cast<std::string>();
    if (kv.second.is_none()) throw py::value_error("override " + key + ": None is not a value");
    out.push_back({key, to_yaml(kv.second, key)});
  }
  return out;
}

config::Node load_table(const std::string& table, const std::vector<config::Override>& overrides) {
  const config::Node root = config::Node::load_file(table);
  config::apply_overrides(root, overrides);
  return root;
}

// Flies on a thread of its own while the calling thread, without the GIL, checks for Python's
// signals every 50 ms (only the main thread sees them): Ctrl-C stops the run as it stops
// `sphere_sim run` (files flushed and closed, run.interrupted), then raises KeyboardInterrupt.
std::string run(const std::string& table, std::optional<std::uint64_t> seed, const std::string& out,
                const std::optional<py::dict>& overrides, std::optional<double> telemetry_rate) {
  sim::SimOptions opt;
  opt.table = table;
  opt.overrides = to_overrides(overrides);
  opt.seed = seed;
  opt.out_dir = out;
  opt.out_reuse = util::RunDirectory::Reuse::RefuseNonEmpty;
  opt.telemetry_rate_hz = telemetry_rate;
  std::string summary;
  bool interrupted = false;
  {
    py::gil_scoped_release release;
    sim::Simulation simulation(opt);  // loads and checks everything: a TableError before anything flies
    std::mutex mu;
    std::condition_variable cv;
    bool finished = false;
    std::exception_ptr error;
    sim::SimSummary s;
    std::thread flight([&] {
      try {
        s = simulation.run();
      } catch (...) {
        error = std::current_exception();
      }
      const std::lock_guard<std::mutex> lock(mu);
      finished = true;
      cv.notify_all();
    });
    std::unique_lock<std::mutex> lock(mu);
    while (!cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return finished; })) {
      lock.unlock();
      {
        py::gil_scoped_acquire gil;
        if (!interrupted && PyErr_CheckSignals() != 0) {
          interrupted = true;
          simulation.request_stop(SIGINT);
        }
      }
      lock.lock();
    }
    lock.unlock();
    flight.join();
    if (error) std::rethrow_exception(error);
    summary = sim::to_json(s).dump();
  }
  if (interrupted) throw py::error_already_set();  // the KeyboardInterrupt PyErr_CheckSignals set
  return summary;
}

py::dict validate(const std::string& table, const std::optional<py::dict>& overrides, bool load_plugins) {
  const std::vector<config::Override> o = to_overrides(overrides);
  sim::TableCheck c;
  {
    py::gil_scoped_release release;
    c = sim::check_table(load_table(table, o), load_plugins, false);
  }
  py::dict d;
  d["plan"] = c.plan;
  d["testbed"] = c.testbed;
  d["spheres"] = c.spheres;
  d["seed"] = c.seed;
  d["duration_limit"] = c.duration_limit;
  d["plugins"] = c.plugins;
  d["unchecked_modules"] = c.unchecked_modules;
  return d;
}

std::string inspect_vehicle(const std::string& vehicle, std::optional<double> thrust,
                            std::optional<std::vector<double>> com) {
  std::optional<Vec3> c;
  if (com) {
    if (com->size() != 3) throw py::value_error("center_of_mass: three numbers [m]");
    c = Vec3((*com)[0], (*com)[1], (*com)[2]);
  }
  if (thrust && !(*thrust > 0.0 && std::isfinite(*thrust))) throw py::value_error("thrust: a positive number [N]");
  return sim::vehicle_report(vehicle, thrust, c).dump();
}

// --- telemetry CSV → numpy ------------------------------------------------------------------------

constexpr std::size_t kTextChars = 24;  // the longest phase name is 16 characters

py::dtype telemetry_dtype(const std::vector<exec::TelemetryColumn>& cols) {
  py::list fields;
  for (const auto& c : cols) {
    const char* format = c.kind == exec::ColumnKind::Real ? "<f8" : c.kind == exec::ColumnKind::Integer ? "<i8" : "<U24";
    fields.append(py::make_tuple(c.name, format));
  }
  return py::dtype::from_args(fields);
}

[[noreturn]] void bad_csv(const std::string& path, std::size_t line, const std::string& what) {
  throw py::value_error(path + ":" + std::to_string(line) + ": " + what);
}

py::array read_telemetry(const std::string& path) {
  const std::vector<exec::TelemetryColumn> cols = exec::telemetry_columns();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw py::value_error(path + ": cannot open the telemetry file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  std::size_t pos = text.find('\n');
  if (pos == std::string::npos) bad_csv(path, 1, "no header line");
  if (text.compare(0, pos, exec::CsvSink::header()) != 0)
    bad_csv(path, 1, "the columns are not those of this version's telemetry (exec::telemetry_columns)");
  std::vector<std::pair<std::size_t, std::size_t>> rows;  // [begin, end) of each data line
  for (std::size_t b = pos + 1; b < text.size();) {
    std::size_t e = text.find('\n', b);
    if (e == std::string::npos) e = text.size();
    if (e > b) rows.emplace_back(b, e);
    b = e + 1;
  }
  py::array out(telemetry_dtype(cols), std::vector<py::ssize_t>{static_cast<py::ssize_t>(rows.size())});
  const auto itemsize = static_cast<std::size_t>(out.itemsize());
  auto* base = static_cast<char*>(out.mutable_data());
  std::memset(base, 0, rows.size() * itemsize);
  std::vector<std::size_t> offsets;
  std::size_t off = 0;
  for (const auto& c : cols) {
    offsets.push_back(off);
    off += c.kind == exec::ColumnKind::Text ? kTextChars * 4 : 8;
  }
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::size_t line = r + 2;
    char* item = base + r * itemsize;
    std::size_t b = rows[r].first;
    const std::size_t end = rows[r].second;
    for (std::size_t k = 0; k < cols.size(); ++k) {
      std::size_t e = text.find(',', b);
      if (e == std::string::npos || e > end) e = end;
      if (k + 1 < cols.size() && e == end) bad_csv(path, line, "too few columns");
      const char* f = text.data() + b;
      const char* l = text.data() + e;
      char* dst = item + offsets[k];
      switch (cols[k].kind) {
        case exec::ColumnKind::Real: {
          double x = std::numeric_limits<double>::quiet_NaN();
          if (f != l && (std::from_chars(f, l, x).ptr != l))
            bad_csv(path, line, "column " + cols[k].name + ": not a number");
          std::memcpy(dst, &x, 8);
          break;
        }
        case exec::ColumnKind::Integer: {
          std::int64_t x = 0;
          if (f == l || std::from_chars(f, l, x).ptr != l) bad_csv(path, line, "column " + cols[k].name + ": not an integer");
          std::memcpy(dst, &x, 8);
          break;
        }
        case exec::ColumnKind::Text: {
          for (std::size_t i = 0; i < std::min<std::size_t>(kTextChars, static_cast<std::size_t>(l - f)); ++i) {
            const std::uint32_t ch = static_cast<unsigned char>(f[i]);
            std::memcpy(dst + 4 * i, &ch, 4);
          }
          break;
        }
      }
      b = e + 1;
    }
    if (b <= end) bad_csv(path, line, "too many columns");
  }
  return out;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "C++ side of the spheres module: runs, checks and telemetry (use the spheres package)";
  static py::exception<config::ConfigError> table_error(m, "TableError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const config::ConfigError& e) {
      py::object err = py::handle(table_error.ptr())(e.what());  // an instance, with the fields below
      err.attr("file") = e.where().file;
      err.attr("line") = e.where().line;
      err.attr("column") = e.where().column;
      err.attr("key_path") = e.key_path();
      err.attr("message") = e.message();
      PyErr_SetObject(table_error.ptr(), err.ptr());
    } catch (const util::RunDirectoryError& e) {
      PyErr_SetString(PyExc_FileExistsError, e.what());
    }
  });
  m.def("run", &run, py::arg("table"), py::arg("seed"), py::arg("out"), py::arg("overrides"),
        py::arg("telemetry_rate"), "flies a table in lockstep; returns summary.json's text");
  m.def("validate", &validate, py::arg("table"), py::arg("overrides"), py::arg("load_plugins"));
  m.def("inspect_vehicle", &inspect_vehicle, py::arg("vehicle"), py::arg("thrust"), py::arg("center_of_mass"));
  m.def("read_telemetry", &read_telemetry, py::arg("path"), "a telemetry CSV as a numpy structured array");
  m.def("resolve", &config::resolve, py::arg("kind"), py::arg("name"),
        "a shipped configuration's path: resolve('tests', 'example2_formation')");
  m.def("telemetry_columns", [] {
    std::vector<std::string> names;
    for (const auto& c : exec::telemetry_columns()) names.push_back(c.name);
    return names;
  });
}
