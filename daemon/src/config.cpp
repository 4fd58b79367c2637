#include "thermoform/daemon_core/config.hpp"

#include <fmt/format.h>

#include <fstream>
#include <set>
#include <stdexcept>

namespace thermoform::daemon_core {

namespace {

using nlohmann::json;

class Reader {
 public:
  Reader(const json& object, std::string name, std::string prefix)
      : object_(object), name_(std::move(name)), prefix_(std::move(prefix))
  {
    if (!object_.is_object()) {
      fail("", fmt::format("expected an object, got {}", object_.type_name()));
    }
  }

  [[noreturn]] void fail(const std::string& key, const std::string& why) const
  {
    const std::string field = prefix_ + key;
    throw std::runtime_error(field.empty() ? fmt::format("{}: {}", name_, why)
                                           : fmt::format("{}: {}: {}", name_, field, why));
  }

  const json* find(const std::string& key)
  {
    seen_.insert(key);
    auto it = object_.find(key);
    return it == object_.end() ? nullptr : &*it;
  }

  void number(const std::string& key, double& out, double min, double max)
  {
    if (const json* v = find(key)) {
      if (!v->is_number()) {
        fail(key, fmt::format("expected a number, got {}", v->type_name()));
      }
      out = v->get<double>();
      if (!(out >= min && out <= max)) {
        fail(key, fmt::format("{} is outside [{}, {}]", out, min, max));
      }
    }
  }

  void string(const std::string& key, std::string& out)
  {
    if (const json* v = find(key)) {
      if (!v->is_string()) {
        fail(key, fmt::format("expected a string, got {}", v->type_name()));
      }
      out = v->get<std::string>();
    }
  }

  void path(const std::string& key, std::filesystem::path& out, const std::filesystem::path& base)
  {
    std::string s;
    if (find(key) == nullptr) {
      return;
    }
    string(key, s);
    out = s.empty() ? std::filesystem::path() : (base / s).lexically_normal();
  }

  void finish() const
  {
    for (const auto& [key, value] : object_.items()) {
      if (!seen_.count(key)) {
        fail(key, "unknown key");
      }
    }
  }

  const std::string& name() const { return name_; }

 private:
  const json& object_;
  std::string name_;
  std::string prefix_;
  std::set<std::string> seen_;
};

}  // namespace

DaemonConfig parse_config(const nlohmann::json& document, const std::string& name,
                          const std::filesystem::path& base_dir)
{
  DaemonConfig config;
  Reader top(document, name, "");
  if (const json* socket = top.find("socket")) {
    Reader r(*socket, name, "socket.");
    std::filesystem::path path = config.socket.path;
    r.path("path", path, base_dir);
    config.socket.path = path;
    std::string mode;
    r.string("mode", mode);
    if (!mode.empty()) {
      std::size_t used = 0;
      unsigned long value = 0;
      try {
        value = std::stoul(mode, &used, 8);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != mode.size() || value > 0777) {
        r.fail("mode", fmt::format("expected an octal string like \"0660\", got \"{}\"", mode));
      }
      config.socket.mode = static_cast<unsigned>(value);
    }
    r.string("group", config.socket.group);
    double queue = static_cast<double>(config.socket.max_queue_bytes);
    r.number("max_queue_bytes", queue, 4096, 1 << 30);
    config.socket.max_queue_bytes = static_cast<std::size_t>(queue);
    r.finish();
  }
  top.path("state_dir", config.state_dir, base_dir);
  top.path("output_dir", config.output_dir, base_dir);
  top.path("spool_dir", config.spool_dir, base_dir);
  top.path("profiles_dir", config.profiles_dir, base_dir);
  if (const json* roots = top.find("allowed_roots")) {
    if (!roots->is_array()) {
      top.fail("allowed_roots", fmt::format("expected an array of paths, got {}", roots->type_name()));
    }
    for (std::size_t i = 0; i < roots->size(); ++i) {
      if (!(*roots)[i].is_string()) {
        top.fail(fmt::format("allowed_roots[{}]", i), "expected a path string");
      }
      config.allowed_roots.push_back((base_dir / (*roots)[i].get<std::string>()).lexically_normal());
    }
  }
  if (const json* device = top.find("device")) {
    if (device->is_string()) {
      config.device = (base_dir / device->get<std::string>()).lexically_normal().string();
    } else if (device->is_object()) {
      config.device = *device;
    } else {
      top.fail("device", "expected a device config object or the path of one");
    }
  }
  top.number("scan_period_ms", config.scan_period_ms, 1.0, 1000.0);
  top.number("time_scale", config.time_scale, 1.0, 1000.0);
  top.number("prompt_timeout_seconds", config.prompt_timeout_seconds, 1.0, 86400.0);
  if (const json* clip = top.find("clip")) {
    Reader r(*clip, name, "clip.");
    // Clip positions come from the device config (drivers' ClipGeometry); only the
    // "moved while heating" tolerance is the daemon's.
    r.number("moved_tolerance_mm", config.clip.moved_tolerance_mm, 0.0, 100.0);
    r.finish();
  }
  top.string("log_level", config.log_level);
  static const std::set<std::string> levels{"trace", "debug", "info", "warn", "error", "critical", "off"};
  if (!levels.count(config.log_level)) {
    top.fail("log_level", fmt::format("\"{}\" is not one of trace, debug, info, warn, error, critical, off",
                                      config.log_level));
  }
  top.finish();
  if (config.allowed_roots.empty()) {
    // Without explicit roots a job may read from the spool and write to the output directory only.
    if (!config.spool_dir.empty()) {
      config.allowed_roots.push_back(config.spool_dir);
    }
    config.allowed_roots.push_back(config.output_dir);
  }
  return config;
}

DaemonConfig load_config(const std::filesystem::path& path)
{
  std::ifstream in(path);
  if (!in) {
    throw std::runtime_error(fmt::format("{}: cannot read the configuration file", path.string()));
  }
  nlohmann::json document;
  try {
    document = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw std::runtime_error(fmt::format("{}: not valid JSON (byte {})", path.string(), e.byte));
  }
  return parse_config(document, path.string(), std::filesystem::absolute(path).parent_path());
}

}  // namespace thermoform::daemon_core
