// SCI registry, plugin loader and the executive-side message semantics.
#include <dlfcn.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "sci_builtins.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/plugin_boundary.hpp"
#include "spheres/sci/registry.hpp"
#include "spheres/sci/types.hpp"

namespace spheres::sci {

const char* kind_name(ModuleKind kind) {
  switch (kind) {
    case ModuleKind::Command: return "command";
    case ModuleKind::Controller: return "controller";
    case ModuleKind::Mixer: return "mixer";
    case ModuleKind::Terminator: return "terminator";
    case ModuleKind::FlowControl: return "flow control";
    case ModuleKind::MultiType: return "multi-type";
    case ModuleKind::DataSharing: return "data sharing";
  }
  return "?";
}

const char* param_type_name(ParamType t) {
  switch (t) {
    case ParamType::Real: return "number";
    case ParamType::Integer: return "integer";
    case ParamType::Vector: return "vector";
    case ParamType::Quaternion: return "quaternion";
    case ParamType::IntegerList: return "integer list";
    case ParamType::Choice: return "choice";
    case ParamType::Maneuver: return "maneuver";
    case ParamType::Sphere: return "sphere";
    case ParamType::SphereList: return "sphere list";
    case ParamType::Flags: return "flags";
  }
  return "?";
}

// --- message semantics (what the executive does with SciMessages) ----------------------------

void receive(const SciMessage& m, int from, SphereShared& s) {
  if (from < 1 || from > kMaxSpheres) return;
  const auto k = static_cast<std::size_t>(from);
  switch (m.type) {
    case SciMessage::Ready:  // ctrl.fReady[sphereID] (4.3.6)
      s.ready_maneuver[k] = m.maneuver;
      s.ready_mask = static_cast<std::uint8_t>(s.ready_mask | sphere_bit(from));
      break;
    case SciMessage::TerminateCommand:  // ctrl.commandedTime / commandedManeuver (4.3.5)
      s.commanded.valid = true;
      s.commanded.test_time = m.test_time + m.delay;
      s.commanded.maneuver = m.maneuver;
      break;
    case SciMessage::ForceTerminate:  // ctrl.forcedTime / forcedManeuver (B.3.6)
      s.forced.valid = true;
      s.forced.maneuver = m.maneuver;
      s.forced.at_test_time = m.test_time + m.delay;
      s.forced.terminate_now = true;
      break;
    case SciMessage::ForceNext:  // forcedTime = WAIT_FOR_TERMINATION
      s.forced.valid = true;
      s.forced.maneuver = m.maneuver;
      s.forced.at_test_time = 0.0;
      s.forced.terminate_now = false;
      break;
    case SciMessage::StateShare:  // pads.state1..3
      s.peer_state[k] = m.state;
      s.peer_valid[k] = true;
      s.peer_time[k] = m.sent_at;
      break;
  }
}

void after_step(const ControlOutputs& out, int self, int maneuver, SphereShared& s) {
  for (const SciMessage& m : out.outbox)
    if (m.type == SciMessage::Ready && self >= 1 && self <= kMaxSpheres) {
      s.ready_maneuver[static_cast<std::size_t>(self)] = maneuver;
      s.ready_mask = static_cast<std::uint8_t>(s.ready_mask | sphere_bit(self));
    }
  if (out.consumed_command) s.commanded.valid = false;
}

void begin_maneuver(SphereShared& s, int maneuver) {
  s.ready_mask = 0;
  for (int k = 1; k <= kMaxSpheres; ++k)
    if (s.ready_maneuver[static_cast<std::size_t>(k)] == maneuver && maneuver != 0)
      s.ready_mask = static_cast<std::uint8_t>(s.ready_mask | sphere_bit(k));
}

// --- registry ---------------------------------------------------------------------------------

Registry::~Registry() = default;

void Registry::check(const ModuleInfo& info) const {
  auto bad = [&](const std::string& what) { throw std::invalid_argument("module '" + info.name + "': " + what); };
  if (info.name.empty()) throw std::invalid_argument("a module needs a name");
  for (char ch : info.name)
    if (!(std::islower(static_cast<unsigned char>(ch)) || std::isdigit(static_cast<unsigned char>(ch)) || ch == '_'))
      bad("names use lower-case letters, digits and '_'");
  if (!std::islower(static_cast<unsigned char>(info.name[0]))) bad("names start with a letter");
  if (!info.factory) bad("no factory");
  if (info.writes & ~allowed_writes(info.kind))
    bad(std::string("declares writes a ") + kind_name(info.kind) + " module may not make");
  if (auto it = modules_.find(info.name); it != modules_.end())
    bad("already registered (" + it->second->origin + ")");
  for (const auto& staged : staging_.added)
    if (staged->name == info.name) bad("registered twice by the same plugin");
  std::set<std::string> names;
  for (const ParamDecl& d : info.params) {
    if (d.name.empty()) bad("a parameter without a name");
    if (!names.insert(d.name).second) bad("parameter '" + d.name + "' declared twice");
    if (d.min > d.max) bad("parameter '" + d.name + "': min > max");
    if ((d.type == ParamType::Vector || d.type == ParamType::Flags || d.type == ParamType::IntegerList) && d.size < 1)
      bad("parameter '" + d.name + "': size must be at least 1");
    if (d.type == ParamType::Choice && d.choices.empty()) bad("parameter '" + d.name + "': no choices");
  }
  for (const ParamDecl& d : info.params) {
    if (d.type != ParamType::Maneuver || d.sphere_param.empty()) continue;
    const auto it = std::find_if(info.params.begin(), info.params.end(),
                                 [&](const ParamDecl& o) { return o.name == d.sphere_param; });
    if (it == info.params.end() || it->type != ParamType::Sphere)
      bad("parameter '" + d.name + "' refers to '" + d.sphere_param + "', which is not a sphere parameter");
  }
}

void Registry::add(ModuleInfo info) {
  check(info);
  if (staging_.active) {
    info.library = staging_.library;
    info.origin = staging_.origin;
    staging_.added.push_back(std::make_shared<const ModuleInfo>(std::move(info)));
    return;
  }
  if (info.origin.empty()) info.origin = "built-in";
  const std::string name = info.name;
  modules_.emplace(name, std::make_shared<const ModuleInfo>(std::move(info)));
}

void Registry::report_plugin_error(const char* message) {
  staging_.error = message ? message : "unknown error";
}

std::shared_ptr<const ModuleInfo> Registry::find(const std::string& name) const {
  const auto it = modules_.find(name);
  return it == modules_.end() ? nullptr : it->second;
}

std::vector<std::string> Registry::names() const {
  std::vector<std::string> out;
  for (const auto& [name, info] : modules_) out.push_back(name);
  return out;
}

ModuleInstance instantiate(std::shared_ptr<const ModuleInfo> info, const ParamValues& params) {
  if (!info || !info->factory) throw std::invalid_argument("no registry entry to instantiate");
  ModuleInstance inst;
  inst.module = info->factory(params);
  if (!inst.module) throw std::invalid_argument("module '" + info->name + "': the factory returned nothing");
  if (inst.module->kind() != info->kind)
    throw std::invalid_argument("module '" + info->name + "' is registered as " + kind_name(info->kind) +
                                " but is a " + kind_name(inst.module->kind()) + " module");
  inst.info = std::move(info);
  return inst;
}

void register_builtin_modules(Registry& registry) {
  builtin::register_motion_modules(registry);
  builtin::register_flow_modules(registry);
}

// --- plugin loader ----------------------------------------------------------------------------

PluginLoader::~PluginLoader() = default;  // handles close when the last ModuleInfo/module using them goes

std::vector<std::string> PluginLoader::loaded() const {
  std::vector<std::string> out;
  for (const Library& l : libraries_) out.push_back(l.path);
  return out;
}

void PluginLoader::load(const std::string& path, Registry& registry, const std::string& listed_at) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw PluginError(PluginError::Code::NotFound, "plugin '" + path + "': no such file");
  const std::string canonical = fs::canonical(path, ec).string();

  Library* lib = nullptr;
  for (Library& l : libraries_)
    if (l.path == canonical) lib = &l;
  if (std::find(registry.plugin_paths_.begin(), registry.plugin_paths_.end(), canonical) != registry.plugin_paths_.end())
    return;
  // What the crash handler names if the library's constructors or its entry point crash.
  const std::string listed = listed_at.empty() ? "" : " listed at " + listed_at;
  const std::string site = "entry point of plugin '" + canonical + "'" + listed;
  install_plugin_crash_handler();
  if (!lib) {
    dlerror();
    const std::string loading = "constructors of plugin '" + canonical + "'" + listed;
    PluginCallScope running(loading.c_str());  // dlopen runs the library's constructors
    void* h = dlopen(canonical.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* why = dlerror();
      throw PluginError(PluginError::Code::NotLoadable,
                        "plugin '" + path + "': cannot load: " + (why ? why : "unknown dlopen error"));
    }
    std::shared_ptr<void> handle(h, [](void* p) { dlclose(p); });
    void* sym = dlsym(h, kPluginEntrySymbol);
    if (!sym)
      throw PluginError(PluginError::Code::MissingEntry, "plugin '" + path + "': does not export " +
                                                             std::string(kPluginEntrySymbol) +
                                                             " (define it with SPHERES_SCI_PLUGIN)");
    PluginEntry entry = nullptr;
    static_assert(sizeof(entry) == sizeof(sym));
    std::memcpy(&entry, &sym, sizeof(entry));  // object → function pointer (POSIX dlsym semantics)
    libraries_.push_back(Library{canonical, std::move(handle), entry});
    lib = &libraries_.back();
  }

  registry.staging_ = Registry::Staging{true, lib->handle, canonical, {}, {}};
  int rc = 0;
  try {
    PluginCallScope running(site.c_str());
    rc = lib->entry(&registry, kAbiVersion);
  } catch (...) {
    // A hand-written entry point (SPHERES_SCI_PLUGIN catches everything itself) may throw
    // anything: all or nothing is registered, and the caller gets a PluginError to locate.
    registry.staging_ = {};
    throw PluginError(PluginError::Code::EntryThrew,
                      "plugin '" + path + "': its entry point threw: " + current_exception_text());
  }
  Registry::Staging staged = std::move(registry.staging_);
  registry.staging_ = {};
  if (rc > 0 && rc != kAbiVersion)
    throw PluginError(PluginError::Code::AbiMismatch,
                      "plugin '" + path + "': built for SCI ABI version " + std::to_string(rc) +
                          ", this program has version " + std::to_string(kAbiVersion) +
                          " (rebuild the plugin against these headers)");
  if (rc != 0)
    throw PluginError(PluginError::Code::RegistrationFailed,
                      "plugin '" + path + "': registration failed" + (staged.error.empty() ? "" : ": " + staged.error));
  for (auto& info : staged.added) registry.modules_.emplace(info->name, std::move(info));
  registry.plugin_paths_.push_back(canonical);
}

}  // namespace spheres::sci
