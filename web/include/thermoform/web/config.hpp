#pragma once
// thermoform-web's settings: the command line's options, and the same keys in a config file (--config).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace thermoform::web {

/// The command line's values, before they become WebOptions. A config file's keys are these names.
struct WebSettings {
  std::string socket = "/run/thermoform/thermoformd.sock";
  std::string listen = "127.0.0.1:8080";
  std::string token_file;
  std::string page_dir;
  std::string three_dir = "/usr/share/javascript/three";
  std::string upload_dir;
  double max_upload_mib = 64;
  std::int64_t max_client_queue_kib = 4096;
  std::vector<std::string> allow_origin;
  double keep_uploads_hours = 168;
};

/// The ranges the command line and the config file both check.
inline constexpr double min_upload_mib = 0.001;
inline constexpr double max_upload_mib = 4096.0;
inline constexpr std::int64_t min_client_queue_kib = 16;
inline constexpr std::int64_t max_client_queue_kib = std::int64_t{1} << 20;
inline constexpr double max_keep_uploads_hours = 87600.0;

/// Reads a config file over `settings`: a JSON object with any of the keys socket, listen, token_file,
/// page_dir, three_dir, upload_dir (strings; relative paths resolve against the file's directory),
/// max_upload_mib, max_client_queue_kib, keep_uploads_hours (numbers, the command line's ranges) and
/// allow_origin (an array of strings). A key present replaces the field; the others stay. Throws
/// base::JsonError, one line naming the file and the key: unknown key, a key written twice, a wrong type,
/// a value out of range, a syntax error (with line and column), a missing file.
void read_web_config(const std::filesystem::path& file, WebSettings& settings);

}  // namespace thermoform::web
