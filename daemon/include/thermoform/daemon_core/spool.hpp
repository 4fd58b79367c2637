#pragma once
// The print-queue spool: job files dropped into <spool>/incoming are validated and submitted.

#include <array>
#include <asio/io_context.hpp>
#include <asio/posix/stream_descriptor.hpp>
#include <asio/steady_timer.hpp>
#include <filesystem>
#include <optional>
#include <string>

namespace thermoform::daemon_core {

class Daemon;

/// What happened to one spooled file.
struct SpoolOutcome {
  bool accepted = false;
  std::string job_id;  ///< when accepted
  std::string error;   ///< when rejected: the one-line reason (also in NAME.error.json)
  std::filesystem::path moved_to;
};

/// Watches <spool>/incoming with inotify for files closed after writing or renamed in
/// (IN_CLOSE_WRITE | IN_MOVED_TO): a file still being written is never read half-way. Each is
/// validated (job schema, paths resolved against incoming/ and kept inside the allowed roots,
/// material exists) and moved atomically to accepted/ (and submitted) or to rejected/ with
/// NAME.error.json beside it. Names starting with '.' are ignored (write to .NAME, then rename).
/// A file is taken exactly once across a kill -9: its job is committed to the store under its accepted/
/// name before the file moves. When the store or the disk refuses (a full disk) the file stays in
/// incoming/ and the folder is scanned again a little later.
class Spool {
 public:
  Spool(asio::io_context& io, std::filesystem::path spool_dir, Daemon& daemon);
  ~Spool();
  /// Creates the directories, processes files already waiting, starts watching.
  /// Throws std::runtime_error naming the directory.
  void start();
  void stop();
  /// Validates and moves one file of incoming/ (exposed for tests).
  SpoolOutcome process(const std::string& name);

 private:
  void read_events();
  /// Processes the files in incoming/, oldest name first (on start and on a retry).
  void process_waiting();
  void schedule_retry();

  asio::io_context& io_;
  std::filesystem::path dir_;
  Daemon& daemon_;
  int inotify_fd_ = -1;
  std::optional<asio::posix::stream_descriptor> stream_;
  std::array<char, 16384> buffer_{};
  asio::steady_timer retry_;
  bool retry_pending_ = false;
};

}  // namespace thermoform::daemon_core
