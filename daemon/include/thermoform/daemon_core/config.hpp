#pragma once
// config/thermoformd.json: the daemon's configuration, validated whole at load time.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "thermoform/daemon_core/forming.hpp"
#include "thermoform/daemon_core/rpc_server.hpp"

namespace thermoform::daemon_core {

struct DaemonConfig {
  SocketOptions socket;
  std::filesystem::path state_dir = "/var/lib/thermoform";        ///< jobs.db
  std::filesystem::path output_dir = "/var/lib/thermoform/jobs";  ///< default plan output root
  std::filesystem::path spool_dir;                                ///< "" disables the spool
  std::filesystem::path profiles_dir = "/etc/thermoform";         ///< materials/, machines/
  std::vector<std::filesystem::path> allowed_roots;               ///< job paths must stay inside these
  nlohmann::json device = nlohmann::json::object();  ///< device config (drivers' schema) or a path
  double scan_period_ms = 10.0;
  double time_scale = 1.0;  ///< > 1 only on simulated backends
  double prompt_timeout_seconds = 600.0;
  /// Nice value of the planning thread (and the simulation threads it starts): planning is
  /// background work, behind the API and the machine thread. Absent: the daemon's own.
  std::optional<int> planning_nice;
  ClipLimits clip;
  std::string log_level = "info";
};

/// Reads and validates a config file. Relative paths are resolved against the file's directory.
/// Unknown keys, wrong types, bad values and JSON syntax errors throw base::JsonError with one line
/// naming the file and the key ("thermoformd.json: socket.mode: expected an octal string like \"0660\"").
[[nodiscard]] DaemonConfig load_config(const std::filesystem::path& path);

/// The same, from an already parsed document; `name` is used in messages, `base_dir` for paths.
[[nodiscard]] DaemonConfig parse_config(const nlohmann::json& document, const std::string& name,
                                        const std::filesystem::path& base_dir);

}  // namespace thermoform::daemon_core
