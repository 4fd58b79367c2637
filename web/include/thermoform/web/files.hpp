#pragma once
// Which files thermoform-web serves: a fixed table of the page's files built at start-up, the outputs
// the daemon lists for a job, and upload names. No path from a client is ever joined to the filesystem.

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

namespace thermoform::web {

/// URL path -> file, fixed when the server starts.
class StaticFiles {
 public:
  /// Every regular file under page_dir as "/relative/path" ("/" is index.html), and, when three_dir holds
  /// Debian's three.js (libjs-three), its ES module build and the glTF loader and orbit controls under
  /// "/three/...". Throws std::runtime_error naming page_dir when it has no index.html.
  StaticFiles(const std::filesystem::path& page_dir, const std::filesystem::path& three_dir);

  /// The file for a URL path (query already removed), or nullptr.
  [[nodiscard]] const std::filesystem::path* find(std::string_view url_path) const;
  [[nodiscard]] std::size_t size() const noexcept { return files_.size(); }
  [[nodiscard]] bool has_three() const noexcept { return has_three_; }

 private:
  std::map<std::string, std::filesystem::path, std::less<>> files_;
  bool has_three_ = false;
};

/// The MIME type for a file name's extension (application/octet-stream when unknown).
[[nodiscard]] std::string_view content_type(const std::filesystem::path& file);

/// The file a job record (job.get's result) lists under outputs[key], or nullopt when the key is not
/// listed, is not a string, or the file is not a regular file.
[[nodiscard]] std::optional<std::filesystem::path> job_output_file(const nlohmann::json& job_record,
                                                                   std::string_view key);

/// The problem with an upload's file name, or nullopt when it is safe: 1-96 characters of [A-Za-z0-9._-],
/// not starting with '.', with one of the model or texture extensions (stl obj ply off png jpg jpeg json).
[[nodiscard]] std::optional<std::string> upload_name_problem(std::string_view name);

/// True when s is 1-64 characters of [A-Za-z0-9_-] (job ids and output keys in URLs).
[[nodiscard]] bool is_plain_word(std::string_view s) noexcept;

/// The value of `key` in a URL's query ("a=1&key=v" -> "v"), undecoded, or nullopt.
[[nodiscard]] std::optional<std::string_view> query_value(std::string_view target, std::string_view key);

/// Writes bytes to dir/name through a temporary file and a rename, so no half-written upload is ever
/// visible. Throws std::runtime_error naming the file.
void write_file_atomically(const std::filesystem::path& dir, const std::string& name, std::string_view bytes);

}  // namespace thermoform::web
