#pragma once
// Real processes for the end-to-end tests: thermoform-mockdev (Modbus TCP, --record) and
// thermoformd on temporary paths, driven through thermoformctl.

#include <fcntl.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace thermoform::daemon_core::testing {

namespace fs = std::filesystem;

/// A child process with stdout and stderr appended to a file (a restarted daemon's log follows the first).
class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const fs::path& log)
  {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      std::vector<char*> args;
      for (const auto& a : argv) {
        args.push_back(const_cast<char*>(a.c_str()));
      }
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }
  ~ChildProcess() { stop(SIGTERM); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// Sends `signal` and reaps the child; returns its wait status (or -1 if already gone).
  int stop(int signal)
  {
    if (pid_ <= 0) {
      return -1;
    }
    ::kill(pid_, signal);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return status;
  }
  [[nodiscard]] pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
};

/// Runs a command line, returns exit status and output.
inline std::pair<int, std::string> run_command(const std::string& command)
{
  std::string out;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  char buffer[4096];
  while (pipe && std::fgets(buffer, sizeof(buffer), pipe)) {
    out += buffer;
  }
  const int status = pipe ? ::pclose(pipe) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

inline std::string slurp(const fs::path& p)
{
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The rig's job: the example tile on the fast test material with a coarse plan (a few seconds, also under
/// the sanitizers): the hil and slow tests are about the machine, the store and the notifications, not the
/// pattern.
inline nlohmann::json coarse_tile_job(const std::string& source_dir)
{
  return nlohmann::json{{"model", source_dir + "/config/examples/tile.obj"},
                        {"material", "test-fast"},
                        {"machine", "paper-former"},
                        {"plan", {{"max_triangle_area_mm2", 20.0}, {"kit", false}, {"dpi", 50.0}}}};
}

/// mockdev + thermoformd with a fast test material (heat_seconds configurable), in a temp dir.
class MachineRig {
 public:
  fs::path dir;
  fs::path record;
  int port = 0;
  static constexpr double clip_speed_mm_per_s = 100.0;  ///< mockdev's crank speed
  static constexpr double clip_down_max_mm = 2.0;       ///< drivers' ClipGeometry default
  std::unique_ptr<ChildProcess> mockdev;
  std::unique_ptr<ChildProcess> daemon;
  /// Extra thermoform-mockdev options (faults, --time-scale ...), read by start_mockdev().
  std::vector<std::string> mockdev_options;
  /// Extra thermoformd configuration keys (spool_dir ...), merged in by start_daemon().
  nlohmann::json daemon_options = nlohmann::json::object();
  const std::string bin = THERMOFORM_BINARY_DIR;
  const std::string src = THERMOFORM_SOURCE_DIR;

  MachineRig(const std::string& name, double heat_seconds, double vacuum_hold_seconds)
  {
    dir = fs::temp_directory_path() / ("tf_rig_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir / "config" / "materials");
    fs::create_directories(dir / "config" / "machines");
    record = dir / "record.jsonl";
    auto material = nlohmann::json::parse(slurp(src + "/config/materials/pe-1mm.json"));
    material["name"] = "test-fast";
    material["heat_seconds"] = heat_seconds;
    material["vacuum_hold_seconds"] = vacuum_hold_seconds;
    std::ofstream(dir / "config" / "materials" / "test-fast.json") << material.dump(2);
    fs::copy(src + "/config/machines/paper-former.json", dir / "config" / "machines" / "paper-former.json");
    std::ofstream(dir / "job.json") << coarse_tile_job(src).dump();
  }
  ~MachineRig()
  {
    daemon.reset();
    mockdev.reset();
    if (std::getenv("THERMOFORM_KEEP_RIG") == nullptr) {
      fs::remove_all(dir);
    }
  }

  [[nodiscard]] bool binaries_exist() const
  {
    return fs::exists(bin + "/drivers/thermoform-mockdev") && fs::exists(bin + "/daemon/thermoformd") &&
           fs::exists(bin + "/daemon/thermoformctl");
  }

  /// Starts mockdev on a free port; returns false if it did not come up.
  bool start_mockdev()
  {
    std::vector<std::string> argv{bin + "/drivers/thermoform-mockdev",
                                  "--tcp",
                                  "127.0.0.1:0",
                                  "--record",
                                  record.string(),
                                  "--operator",
                                  "auto",
                                  "--clip-speed",
                                  std::to_string(clip_speed_mm_per_s),
                                  "--control",
                                  mock_control().string()};
    argv.insert(argv.end(), mockdev_options.begin(), mockdev_options.end());
    mockdev = std::make_unique<ChildProcess>(argv, dir / "mockdev.log");
    const std::regex listening(R"(listening on .*:(\d+))");
    for (int i = 0; i < 200; ++i) {
      std::smatch m;
      const auto log = slurp(dir / "mockdev.log");
      if (std::regex_search(log, m, listening)) {
        port = std::stoi(m[1]);
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }

  [[nodiscard]] fs::path socket() const { return dir / "d.sock"; }
  [[nodiscard]] fs::path mock_control() const { return dir / "md.sock"; }

  /// A connected Unix stream socket to `path`, or -1.
  static int connect_unix(const fs::path& path)
  {
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    const std::string p = path.string();
    std::memcpy(address.sun_path, p.c_str(), std::min(p.size() + 1, sizeof(address.sun_path) - 1));
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd >= 0 && ::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
      ::close(fd);
      return -1;
    }
    return fd;
  }

  /// One command on the mockdev's control socket (docs/drivers.md); its reply line, or "" if unreachable.
  [[nodiscard]] std::string mock(const std::string& command) const
  {
    const int fd = connect_unix(mock_control());
    std::string reply;
    if (fd >= 0) {
      const std::string line = command + "\n";
      if (::send(fd, line.data(), line.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(line.size())) {
        char c = 0;
        while (::recv(fd, &c, 1, 0) == 1 && c != '\n') {
          reply += c;
        }
      }
    }
    if (fd >= 0) {
      ::close(fd);
    }
    return reply;
  }

  /// Starts thermoformd against the mockdev (real time: Modbus TCP is not a simulated backend).
  bool start_daemon()
  {
    nlohmann::json device{{"name", "rig"},
                          {"devices",
                           {{"io",
                             {{"driver", "modbus_tcp"},
                              {"host", "127.0.0.1"},
                              {"port", port},
                              {"response_timeout_ms", 200},
                              {"watchdog_timeout_ms", 1000}}}}},
                          {"signals",
                           {{"heater", {{"device", "io"}, {"coil", 0}}},
                            {"pump", {{"device", "io"}, {"coil", 1}}},
                            {"estop", {{"device", "io"}, {"discrete_input", 0}}},
                            {"container_present", {{"device", "io"}, {"discrete_input", 1}}},
                            {"clip_height_mm", {{"device", "io"}, {"input_register", 0}, {"scale", 0.1}}},
                            // mockdev's sheet sensor (docs/modbus.md): 20.0 C at rest.
                            {"sheet_temp_c",
                             {{"device", "io"},
                              {"input_register", 3},
                              {"scale", 0.1},
                              {"signed", true},
                              {"absent_value", 32768}}}}}};
    nlohmann::json config{{"socket", {{"path", socket().string()}, {"mode", "0600"}, {"group", ""}}},
                          {"state_dir", (dir / "state").string()},
                          {"output_dir", (dir / "jobs").string()},
                          {"profiles_dir", (dir / "config").string()},
                          {"allowed_roots", {src + "/config", dir.string()}},
                          {"device", device},
                          {"log_level", "info"}};
    config.update(daemon_options);
    std::ofstream(dir / "thermoformd.json") << config.dump(2);
    fs::remove(socket());  // a killed daemon's socket file must not count as the new one listening
    daemon = std::make_unique<ChildProcess>(std::vector<std::string>{bin + "/daemon/thermoformd", "--config",
                                                                     (dir / "thermoformd.json").string()},
                                            dir / "thermoformd.log");
    for (int i = 0; i < 300; ++i) {
      // The file appears at bind(), connections are accepted after listen().
      if (const int fd = connect_unix(socket()); fd >= 0) {
        ::close(fd);
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }

  /// thermoformctl with the rig's socket; returns (exit code, output).
  std::pair<int, std::string> ctl(const std::string& args) const
  {
    return run_command(bin + "/daemon/thermoformctl --socket " + socket().string() + " " + args);
  }
  /// `thermoformctl watch ID --until STATE`, bounded: exit code 124 (coreutils timeout) if the job has not
  /// got there in `timeout` (a plan that never ends fails the test instead of hanging it).
  std::pair<int, std::string> watch_until(const std::string& id, const std::string& state,
                                          std::chrono::seconds timeout = std::chrono::seconds(180)) const
  {
    return run_command("timeout " + std::to_string(timeout.count()) + " " + bin +
                       "/daemon/thermoformctl --socket " + socket().string() + " watch " + id + " --until " +
                       state);
  }
  nlohmann::json ctl_json(const std::string& args) const
  {
    auto [code, out] = ctl("--json " + args);
    return nlohmann::json::parse(out, nullptr, false);
  }

  /// Polls until the machine step is `step` or the job leaves `forming`.
  bool wait_step(const std::string& step, std::chrono::seconds timeout) const
  {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      auto status = ctl_json("status");
      if (status.is_object() && status["step"] == step) {
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  /// The record's events.
  [[nodiscard]] std::vector<nlohmann::json> events() const
  {
    std::vector<nlohmann::json> out;
    std::istringstream lines(slurp(record));
    for (std::string line; std::getline(lines, line);) {
      auto j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_object()) {
        out.push_back(j);
      }
    }
    return out;
  }
};

}  // namespace thermoform::daemon_core::testing
