#include "thermoform/daemon_core/config.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "thermoform/base/strict_json.hpp"

namespace thermoform::daemon_core {

namespace {

std::filesystem::path resolved(const std::string& path, const std::filesystem::path& base_dir)
{
  return path.empty() ? std::filesystem::path() : (base_dir / path).lexically_normal();
}

void read_path(base::ObjectReader& r, std::string_view key, std::filesystem::path& out,
               const std::filesystem::path& base_dir)
{
  if (auto path = r.optional_string(key)) {
    out = resolved(*path, base_dir);
  }
}

void read_socket(base::ObjectReader& r, SocketOptions& socket, const std::filesystem::path& base_dir)
{
  read_path(r, "path", socket.path, base_dir);
  const std::string mode = r.string_or("mode", "");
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
    socket.mode = static_cast<unsigned>(value);
  }
  socket.group = r.string_or("group", socket.group);
  socket.max_queue_bytes = static_cast<std::size_t>(
      r.number_or("max_queue_bytes", static_cast<double>(socket.max_queue_bytes), {4096, 1 << 30}));
  r.finish();
}

}  // namespace

DaemonConfig parse_config(const nlohmann::json& document, const std::string& name,
                          const std::filesystem::path& base_dir)
{
  DaemonConfig config;
  base::ObjectReader top(document, name);
  if (auto socket = top.optional_object("socket")) {
    read_socket(*socket, config.socket, base_dir);
  }
  read_path(top, "state_dir", config.state_dir, base_dir);
  read_path(top, "output_dir", config.output_dir, base_dir);
  read_path(top, "spool_dir", config.spool_dir, base_dir);
  read_path(top, "profiles_dir", config.profiles_dir, base_dir);
  for (const auto& root : top.optional_strings("allowed_roots").value_or(std::vector<std::string>{})) {
    config.allowed_roots.push_back((base_dir / root).lexically_normal());
  }
  if (const nlohmann::json* device = top.optional_value("device")) {
    if (device->is_string()) {
      config.device = (base_dir / device->get<std::string>()).lexically_normal().string();
    } else if (device->is_object()) {
      config.device = *device;
    } else {
      top.fail("device", "expected a device config object or the path of one");
    }
  }
  config.scan_period_ms = top.number_or("scan_period_ms", config.scan_period_ms, {1.0, 1000.0});
  config.time_scale = top.number_or("time_scale", config.time_scale, {1.0, 1000.0});
  config.prompt_timeout_seconds =
      top.number_or("prompt_timeout_seconds", config.prompt_timeout_seconds, {1.0, 86400.0});
  if (auto nice = top.optional_integer("planning_nice", {-20, 19})) {
    config.planning_nice = static_cast<int>(*nice);
  }
  if (auto clip = top.optional_object("clip")) {
    // Clip positions come from the device config (drivers' ClipGeometry); only the
    // "moved while heating" tolerance is the daemon's.
    config.clip.moved_tolerance_mm =
        clip->number_or("moved_tolerance_mm", config.clip.moved_tolerance_mm, {0.0, 100.0});
    clip->finish();
  }
  config.log_level = top.choice_or("log_level", config.log_level,
                                   {"trace", "debug", "info", "warn", "error", "critical", "off"});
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
  return parse_config(base::read_json_file(path), path.string(),
                      std::filesystem::absolute(path).parent_path());
}

}  // namespace thermoform::daemon_core
