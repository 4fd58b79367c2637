#pragma once
// Outputs are written to a temporary name beside the target and renamed into
// place, so a failure never leaves a half-written file under the real name.

#include <filesystem>
#include <string>

namespace thermoform::sim::detail {

/// A temporary path beside `target`; commit() renames it onto the target,
/// the destructor removes it if commit() was never reached.
class PendingFile {
 public:
  explicit PendingFile(std::filesystem::path target);
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;
  ~PendingFile();
  [[nodiscard]] const std::filesystem::path& temp_path() const { return temp_; }
  /// Renames the temporary file onto the target; throws std::runtime_error naming the target.
  void commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  bool committed_ = false;
};

/// Writes `content` to `path` through a PendingFile; throws std::runtime_error naming the path.
void write_text_file(const std::filesystem::path& path, const std::string& content);

}  // namespace thermoform::sim::detail
