#pragma once
// The job object: the same schema for a spool job file and for `job.submit` (docs/jobs.md).

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

namespace thermoform::protocol {

/// What to plan and form. Paths are as written; resolve_job_paths() makes them absolute.
struct JobSpec {
  std::string name;        ///< free text for the operator, optional in JSON ("" if absent)
  std::string model;       ///< model file (STL/OBJ/PLY/OFF)
  std::string texture;     ///< texture image or "" (per-vertex colours in the model)
  std::string vents_file;  ///< the user's vents (an edited vents.json) or "" (the plan places them)
  std::string material;    ///< material profile name (config/materials/NAME.json)
  std::string machine;     ///< machine profile name (config/machines/NAME.json)
  std::string output_dir;  ///< where the plan writes pattern, vented model and report ("" = daemon default)
  nlohmann::json plan = nlohmann::json::object();  ///< plan options: string -> number|bool|string
};

/// Validates a job object. Throws RpcError(invalid_job) with a one-line message naming the
/// field ("job.material: expected a string") when a key is unknown, missing or mistyped.
[[nodiscard]] JobSpec parse_job_spec(const nlohmann::json& job);

/// The job object, as parse_job_spec accepts it.
[[nodiscard]] nlohmann::json to_json(const JobSpec& job);

/// Resolves model, texture, vents_file and output_dir against base_dir and checks each stays inside one of
/// allowed_roots (after normalising "..", and following symlinks of existing parts).
/// Throws RpcError(invalid_job) naming the field and the root list.
[[nodiscard]] JobSpec resolve_job_paths(const JobSpec& job, const std::filesystem::path& base_dir,
                                        const std::vector<std::filesystem::path>& allowed_roots);

}  // namespace thermoform::protocol
