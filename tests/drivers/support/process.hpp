#pragma once

// Test helpers that spawn real processes (thermoform-mockdev, socat) and always kill them: at the end
// of scope (RAII, also when an assertion fails) and, via PR_SET_PDEATHSIG, when the test binary dies.

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace thermoform::drivers::testing {

/// The full path of `name` on PATH, or nullopt.
std::optional<std::string> find_program(const std::string& name);

/// A fresh directory under /tmp, removed with its contents at scope end.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// A child process with its stdout (and stderr, merged) on a pipe.
class Subprocess {
 public:
  /// Starts argv[0] (a path) with the arguments; throws std::runtime_error if it cannot.
  explicit Subprocess(const std::vector<std::string>& argv);
  ~Subprocess();
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;
  /// The next output line containing `needle`, or nullopt after `timeout` (or at EOF).
  std::optional<std::string> wait_for_line(const std::string& needle, std::chrono::milliseconds timeout);
  /// SIGTERM, then SIGKILL after `grace`; returns the exit status (as from waitpid) or -1.
  int stop(std::chrono::milliseconds grace = std::chrono::milliseconds(2000));
  /// Waits up to `timeout` for the process to exit by itself; returns the exit code or nullopt.
  std::optional<int> wait_exit(std::chrono::milliseconds timeout);
  /// Everything read from its output so far.
  [[nodiscard]] const std::string& output() const { return output_; }
  [[nodiscard]] pid_t pid() const { return pid_; }

 private:
  bool read_some(std::chrono::milliseconds timeout);
  pid_t pid_ = -1;
  int out_fd_ = -1;
  std::string output_;
  std::size_t scanned_ = 0;
  bool reaped_ = false;
  int status_ = 0;
};

/// A socat pty pair: two linked pseudo terminals at dir/a and dir/b.
class PtyPair {
 public:
  /// nullopt reason if socat is missing; throws if it does not come up.
  explicit PtyPair(const std::filesystem::path& dir);
  [[nodiscard]] std::string a() const { return (dir_ / "a").string(); }
  [[nodiscard]] std::string b() const { return (dir_ / "b").string(); }

 private:
  std::filesystem::path dir_;
  std::optional<Subprocess> socat_;
};

/// A running thermoform-mockdev with a control socket.
class Mockdev {
 public:
  /// `transport_args` e.g. {"--tcp", "127.0.0.1:0"} or {"--rtu", pty}; extra args follow.
  Mockdev(const std::filesystem::path& dir, std::vector<std::string> args);
  /// The bound TCP port (0 for RTU).
  [[nodiscard]] int port() const { return port_; }
  /// Sends one control command and returns the reply line (without newline).
  std::string control(const std::string& command);
  Subprocess& process() { return *process_; }
  [[nodiscard]] std::string control_path() const { return control_; }

 private:
  std::string control_;
  int port_ = 0;
  std::optional<Subprocess> process_;
};

/// The path of the built thermoform-mockdev.
std::string mockdev_path();

}  // namespace thermoform::drivers::testing
