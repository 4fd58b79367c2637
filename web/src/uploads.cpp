#include "thermoform/web/uploads.hpp"

#include <algorithm>
#include <array>
#include <map>

#include "thermoform/web/access.hpp"

namespace thermoform::web {

namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {

constexpr std::string_view folder_prefix = "upload-";
constexpr std::array<std::string_view, 4> terminal_states = {"done", "failed", "cancelled", "interrupted"};

/// The two spellings of the upload directory a job's path may start with: as given, and with its
/// symlinks resolved (the daemon resolves a job's paths before it stores them).
std::vector<std::string> upload_dir_spellings(const fs::path& upload_dir)
{
  std::vector<std::string> out{upload_dir.lexically_normal().string()};
  std::error_code ec;
  const auto resolved = fs::weakly_canonical(upload_dir, ec);
  if (!ec && resolved.string() != out.front()) {
    out.push_back(resolved.string());
  }
  for (auto& s : out) {
    if (!s.ends_with('/')) {
      s.push_back('/');
    }
  }
  return out;
}

/// The upload folder a job's path lies in ("" if none): the first component after the upload directory.
std::string folder_of(const std::string& path, const std::vector<std::string>& spellings)
{
  for (const auto& dir : spellings) {
    if (path.starts_with(dir)) {
      const auto rest = std::string_view(path).substr(dir.size());
      const auto slash = rest.find('/');
      if (slash != std::string_view::npos && is_upload_folder_name(rest.substr(0, slash))) {
        return std::string(rest.substr(0, slash));
      }
    }
  }
  return {};
}

/// For each folder a job names: the latest time one of its jobs ended, or nullopt while one runs.
std::map<std::string, std::optional<WallClock::time_point>> claims(const Json& jobs,
                                                                   const fs::path& upload_dir)
{
  const auto spellings = upload_dir_spellings(upload_dir);
  std::map<std::string, std::optional<WallClock::time_point>> out;
  for (const auto& record : jobs) {
    if (!record.is_object() || !record.contains("job") || !record["job"].is_object()) {
      continue;
    }
    const std::string state = record.value("state", "");
    const bool ended =
        std::find(terminal_states.begin(), terminal_states.end(), state) != terminal_states.end();
    const auto updated =
        WallClock::time_point(std::chrono::milliseconds(record.value("updated_unix_ms", 0LL)));
    for (const char* key : {"model", "texture", "vents_file"}) {
      const auto& value = record["job"].value(key, Json());
      if (!value.is_string()) {
        continue;
      }
      const auto folder = folder_of(value.get<std::string>(), spellings);
      if (folder.empty()) {
        continue;
      }
      auto [it, fresh] = out.try_emplace(folder, updated);
      if (!ended) {
        it->second.reset();
      } else if (!fresh && it->second) {
        it->second = std::max(*it->second, updated);
      }
    }
  }
  return out;
}

}  // namespace

bool is_upload_folder_name(std::string_view name) noexcept
{
  if (name.size() != folder_prefix.size() + 16 || !name.starts_with(folder_prefix)) {
    return false;
  }
  return std::all_of(name.begin() + static_cast<std::ptrdiff_t>(folder_prefix.size()), name.end(),
                     [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

std::string new_upload_folder_name()
{
  return std::string(folder_prefix) + generate_token().substr(0, 16);
}

std::vector<UploadFolder> list_upload_folders(const fs::path& upload_dir)
{
  std::vector<UploadFolder> out;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(upload_dir, ec)) {
    const auto name = entry.path().filename().string();
    std::error_code entry_ec;
    if (!is_upload_folder_name(name) || entry.is_symlink(entry_ec) || !entry.is_directory(entry_ec)) {
      continue;
    }
    const auto written = fs::last_write_time(entry.path(), entry_ec);
    if (entry_ec) {
      continue;
    }
    out.push_back(
        {name, std::chrono::time_point_cast<WallClock::duration>(std::chrono::file_clock::to_sys(written))});
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  return out;
}

std::vector<std::string> upload_folders_to_remove(const std::vector<UploadFolder>& folders,
                                                  const Json& job_list, const fs::path& upload_dir,
                                                  WallClock::time_point now, const UploadRetention& retention)
{
  std::vector<std::string> out;
  if (!job_list.is_object() || !job_list.contains("jobs") || !job_list["jobs"].is_array()) {
    return out;
  }
  const auto claimed = claims(job_list["jobs"], upload_dir);
  for (const auto& folder : folders) {
    const auto it = claimed.find(folder.name);
    if (it == claimed.end()) {
      if (now - folder.modified >= retention.unclaimed) {
        out.push_back(folder.name);
      }
    } else if (it->second && now - *it->second >= retention.after_job_end) {
      out.push_back(folder.name);
    }
  }
  return out;
}

bool upload_folder_in_use(const Json& job_list, const fs::path& upload_dir, std::string_view name)
{
  if (!job_list.is_object() || !job_list.contains("jobs") || !job_list["jobs"].is_array()) {
    return true;
  }
  return claims(job_list["jobs"], upload_dir).contains(std::string(name));
}

bool remove_upload_folder(const fs::path& upload_dir, std::string_view name)
{
  if (!is_upload_folder_name(name)) {
    return false;
  }
  const auto folder = upload_dir / std::string(name);
  std::error_code ec;
  const auto status = fs::symlink_status(folder, ec);
  if (ec || !fs::is_directory(status)) {
    return false;
  }
  // remove_all does not follow symlinks inside the folder: it removes the links, not their targets.
  return fs::remove_all(folder, ec) > 0 && !ec;
}

}  // namespace thermoform::web
