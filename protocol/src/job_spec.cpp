#include "thermoform/protocol/job_spec.hpp"

#include <fmt/format.h>

#include <array>
#include <system_error>

#include "thermoform/base/strict_json.hpp"
#include "thermoform/protocol/jsonrpc.hpp"

namespace thermoform::protocol {

namespace {

RpcError job_error(const std::string& message, std::string_view field)
{
  return RpcError(ErrorCode::invalid_job, message, Json{{"field", field}});
}

bool is_profile_name(std::string_view name)
{
  // A name, not a path: it selects config/<kind>/NAME.json and must not climb out of it.
  if (name.empty() || name.size() > 64) {
    return false;
  }
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
                    c == '_' || c == '.';
    if (!ok) {
      return false;
    }
  }
  return name != "." && name != "..";
}

}  // namespace

JobSpec parse_job_spec(const nlohmann::json& job)
{
  static constexpr std::array<base::FieldSpec, 8> fields{{{"name", base::JsonType::string, false},
                                                          {"model", base::JsonType::string, true},
                                                          {"texture", base::JsonType::string, false},
                                                          {"vents_file", base::JsonType::string, false},
                                                          {"material", base::JsonType::string, true},
                                                          {"machine", base::JsonType::string, true},
                                                          {"output_dir", base::JsonType::string, false},
                                                          {"plan", base::JsonType::object, false}}};
  try {
    base::ObjectReader r(job, "", "job");
    r.check(fields);
    JobSpec spec;
    spec.name = r.string_or("name", "");
    spec.texture = r.string_or("texture", "");
    spec.vents_file = r.string_or("vents_file", "");
    spec.output_dir = r.string_or("output_dir", "");
    for (auto [key, value] : {std::pair{"model", &spec.model}, std::pair{"material", &spec.material},
                              std::pair{"machine", &spec.machine}}) {
      *value = r.string(key);
      if (value->empty()) {
        r.fail(key, "must not be empty");
      }
    }
    for (auto [key, value] : {std::pair{"material", spec.material}, std::pair{"machine", spec.machine}}) {
      if (!is_profile_name(value)) {
        r.fail(key, fmt::format("\"{}\" is not a profile name (letters, digits, - _ .)", value));
      }
    }
    if (auto plan = r.optional_object("plan")) {
      for (const auto& [key, value] : plan->entries().items()) {
        if (!value.is_number() && !value.is_boolean() && !value.is_string()) {
          plan->fail(key, fmt::format("expected a number, boolean or string, got {}", value.type_name()));
        }
      }
      spec.plan = plan->entries();
    }
    return spec;
  } catch (const base::JsonError& e) {
    throw to_rpc_error(e, ErrorCode::invalid_job);
  }
}

nlohmann::json to_json(const JobSpec& job)
{
  nlohmann::json out{{"model", job.model}, {"material", job.material}, {"machine", job.machine}};
  if (!job.name.empty()) {
    out["name"] = job.name;
  }
  if (!job.texture.empty()) {
    out["texture"] = job.texture;
  }
  if (!job.vents_file.empty()) {
    out["vents_file"] = job.vents_file;
  }
  if (!job.output_dir.empty()) {
    out["output_dir"] = job.output_dir;
  }
  if (!job.plan.empty()) {
    out["plan"] = job.plan;
  }
  return out;
}

namespace {

std::filesystem::path canonical_as_far_as_exists(const std::filesystem::path& path)
{
  // weakly_canonical follows symlinks of the existing prefix and normalises the rest, so a
  // symlink inside an allowed root pointing outside is caught as well as "../".
  std::error_code ec;
  auto result = std::filesystem::weakly_canonical(path, ec);
  return ec ? path.lexically_normal() : result;
}

bool inside(const std::filesystem::path& path, const std::filesystem::path& root)
{
  auto p = path.begin();
  for (auto r = root.begin(); r != root.end(); ++r, ++p) {
    if (r->empty()) {
      continue;  // trailing slash of the root
    }
    if (p == path.end() || *p != *r) {
      return false;
    }
  }
  return true;
}

}  // namespace

JobSpec resolve_job_paths(const JobSpec& job, const std::filesystem::path& base_dir,
                          const std::vector<std::filesystem::path>& allowed_roots)
{
  JobSpec resolved = job;
  std::vector<std::filesystem::path> roots;
  std::string root_list;
  for (const auto& root : allowed_roots) {
    roots.push_back(canonical_as_far_as_exists(std::filesystem::absolute(root)));
    root_list += (root_list.empty() ? "" : ", ") + roots.back().string();
  }
  auto resolve = [&](std::string& value, std::string_view field) {
    if (value.empty()) {
      return;
    }
    std::filesystem::path path(value);
    if (path.is_relative()) {
      path = base_dir / path;
    }
    path = canonical_as_far_as_exists(std::filesystem::absolute(path));
    bool ok = false;
    for (const auto& root : roots) {
      ok = ok || inside(path, root);
    }
    if (!ok) {
      throw job_error(fmt::format("job.{}: {} is outside the allowed roots ({})", field, path.string(),
                                  root_list.empty() ? "none configured" : root_list),
                      field);
    }
    value = path.string();
  };
  resolve(resolved.model, "model");
  resolve(resolved.texture, "texture");
  resolve(resolved.vents_file, "vents_file");
  resolve(resolved.output_dir, "output_dir");
  return resolved;
}

}  // namespace thermoform::protocol
