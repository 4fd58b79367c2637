#include "thermoform/protocol/job_spec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <system_error>

#include "thermoform/protocol/jsonrpc.hpp"

namespace thermoform::protocol {

namespace {

RpcError job_error(const std::string& message, std::string_view field)
{
  return RpcError(ErrorCode::invalid_job, message, Json{{"field", field}});
}

std::string read_string(const Json& job, std::string_view key, bool required)
{
  auto it = job.find(key);
  if (it == job.end()) {
    if (required) {
      throw job_error(fmt::format("job.{}: missing", key), key);
    }
    return {};
  }
  if (!it->is_string()) {
    throw job_error(fmt::format("job.{}: expected a string, got {}", key, it->type_name()), key);
  }
  auto value = it->get<std::string>();
  if (required && value.empty()) {
    throw job_error(fmt::format("job.{}: must not be empty", key), key);
  }
  return value;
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
  if (!job.is_object()) {
    throw job_error(fmt::format("job: expected an object, got {}", job.type_name()), "job");
  }
  static constexpr std::string_view known[] = {"name",    "model",      "texture", "material",
                                               "machine", "output_dir", "plan"};
  for (const auto& [key, value] : job.items()) {
    if (std::find(std::begin(known), std::end(known), key) == std::end(known)) {
      throw job_error(fmt::format("job.{}: unknown field", key), key);
    }
  }
  JobSpec spec;
  spec.name = read_string(job, "name", false);
  spec.model = read_string(job, "model", true);
  spec.texture = read_string(job, "texture", false);
  spec.material = read_string(job, "material", true);
  spec.machine = read_string(job, "machine", true);
  spec.output_dir = read_string(job, "output_dir", false);
  for (const auto* kind : {"material", "machine"}) {
    const auto& value = std::string_view(kind) == "material" ? spec.material : spec.machine;
    if (!is_profile_name(value)) {
      throw job_error(
          fmt::format("job.{}: \"{}\" is not a profile name (letters, digits, - _ .)", kind, value), kind);
    }
  }
  if (auto plan = job.find("plan"); plan != job.end()) {
    if (!plan->is_object()) {
      throw job_error(fmt::format("job.plan: expected an object, got {}", plan->type_name()), "plan");
    }
    for (const auto& [key, value] : plan->items()) {
      if (!value.is_number() && !value.is_boolean() && !value.is_string()) {
        throw job_error(
            fmt::format("job.plan.{}: expected a number, boolean or string, got {}", key, value.type_name()),
            "plan." + key);
      }
    }
    spec.plan = *plan;
  }
  return spec;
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
  resolve(resolved.output_dir, "output_dir");
  return resolved;
}

}  // namespace thermoform::protocol
