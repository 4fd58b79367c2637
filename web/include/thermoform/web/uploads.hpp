#pragma once
// The upload folders of thermoform-web (--upload-dir/upload-RANDOM/) and when they go: a folder stays
// while a job names a file in it and for a retention after that job has ended; a folder no job names
// (the daemon rejected its job, or the page never submitted one) goes after a short grace. Nothing
// outside the upload directory is ever removed.

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace thermoform::web {

using WallClock = std::chrono::system_clock;

/// An upload folder directly inside the upload directory, and when it was last written.
struct UploadFolder {
  std::string name;  ///< "upload-" and 16 hex digits
  WallClock::time_point modified;
};

/// How long upload folders are kept.
struct UploadRetention {
  std::chrono::seconds after_job_end = std::chrono::hours(168);  ///< --keep-uploads-hours
  std::chrono::seconds unclaimed = std::chrono::hours(1);        ///< no job names the folder
};

/// True when `name` is an upload folder's name: "upload-" and 16 lowercase hex digits.
[[nodiscard]] bool is_upload_folder_name(std::string_view name) noexcept;

/// A fresh upload folder's name ("upload-" and 16 random hex digits).
[[nodiscard]] std::string new_upload_folder_name();

/// The upload folders directly in upload_dir: real directories (no symlinks) with an upload folder's name.
/// A missing or unreadable directory has none.
[[nodiscard]] std::vector<UploadFolder> list_upload_folders(const std::filesystem::path& upload_dir);

/// The names of the folders to remove, given job.list's result. A job names a folder when its model,
/// texture or vents_file lies inside it (upload_dir as given or with its symlinks resolved). A named folder
/// is removed only when every job naming it has ended (done, failed, cancelled, interrupted) at least
/// `after_job_end` before `now` (updated_unix_ms); a folder no job names, once it is `unclaimed` old.
/// Removes nothing when job_list holds no "jobs" array: without the list nobody can tell. `now` is passed
/// in so that tests choose the time.
[[nodiscard]] std::vector<std::string> upload_folders_to_remove(const std::vector<UploadFolder>& folders,
                                                                const nlohmann::json& job_list,
                                                                const std::filesystem::path& upload_dir,
                                                                WallClock::time_point now,
                                                                const UploadRetention& retention);

/// True when a job of job_list (job.list's result) names a file inside upload_dir/name, or when job_list
/// holds no "jobs" array (nobody can tell, so the folder counts as in use).
[[nodiscard]] bool upload_folder_in_use(const nlohmann::json& job_list,
                                        const std::filesystem::path& upload_dir, std::string_view name);

/// Removes upload_dir/name and what it holds, only if `name` is an upload folder's name and that entry is a
/// real directory (a symlink is never followed). Returns false when it removed nothing.
bool remove_upload_folder(const std::filesystem::path& upload_dir, std::string_view name);

}  // namespace thermoform::web
