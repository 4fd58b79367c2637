// thermoform-scan-bench: round-trip latency of a full I/O scan over Modbus TCP on loopback against
// thermoform-mockdev (spawned here unless --tcp names a running server). Reports percentiles.
#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "thermoform/base/clock.hpp"
#include "thermoform/drivers/device_config.hpp"
#include "thermoform/drivers/machine_io.hpp"

namespace td = thermoform::drivers;
namespace tb = thermoform::base;

namespace {

struct Child {
  pid_t pid = -1;
  ~Child()
  {
    if (pid > 0) {
      kill(pid, SIGTERM);
      waitpid(pid, nullptr, 0);
    }
  }
};

/// Starts mockdev on a free port; returns the port or -1.
int spawn_mockdev(const std::string& path, Child& child)
{
  int fds[2];
  if (pipe(fds) != 0) {
    return -1;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  std::vector<std::string> args{path, "--tcp", "127.0.0.1:0", "--operator", "none"};
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (auto& a : args) {
    argv.push_back(a.data());
  }
  argv.push_back(nullptr);
  int rc = posix_spawn(&child.pid, path.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  if (rc != 0) {
    child.pid = -1;
    close(fds[0]);
    return -1;
  }
  std::string out;
  char buf[256];
  pollfd p{fds[0], POLLIN, 0};
  while (out.find('\n') == std::string::npos && poll(&p, 1, 5000) > 0) {
    ssize_t n = read(fds[0], buf, sizeof(buf));
    if (n <= 0) {
      break;
    }
    out.append(buf, static_cast<std::size_t>(n));
  }
  close(fds[0]);
  auto colon = out.rfind(':', out.find(" unit"));
  return colon == std::string::npos ? -1 : std::atoi(out.c_str() + colon + 1);
}

double percentile(std::vector<double> v, double q)
{
  std::sort(v.begin(), v.end());
  auto i = static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  return v[std::min(i, v.size() - 1)];
}

}  // namespace

int main(int argc, char** argv)
{
  CLI::App app{"thermoform-scan-bench: Modbus TCP full-scan round-trip latency (p50/p99)"};
  std::string tcp;
  std::string mockdev =
      (std::filesystem::canonical("/proc/self/exe").parent_path() / "thermoform-mockdev").string();
  int scans = 5000;
  int warmup = 200;
  app.add_option("--tcp", tcp, "HOST:PORT of a running server (default: spawn mockdev)");
  app.add_option("--mockdev", mockdev, "thermoform-mockdev to spawn")->capture_default_str();
  app.add_option("--scans", scans, "measured scans")->check(CLI::Range(10, 10000000))->capture_default_str();
  app.add_option("--warmup", warmup, "unmeasured scans first")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  Child child;
  std::string host = "127.0.0.1";
  int port = 0;
  if (tcp.empty()) {
    port = spawn_mockdev(mockdev, child);
    if (port <= 0) {
      fmt::print(stderr, "thermoform-scan-bench: {}: could not start mockdev\n", mockdev);
      return 1;
    }
  } else {
    auto colon = tcp.rfind(':');
    host = tcp.substr(0, colon);
    port = std::atoi(tcp.c_str() + colon + 1);
  }
  td::DeviceConfig config = td::parse_device_config(
      fmt::format(R"({{"name": "bench", "devices": {{"io": {{"driver": "modbus_tcp", "host": "{}", "port": {},
        "response_timeout_ms": 500, "watchdog_timeout_ms": 1000}}}},
        "signals": {{"heater": {{"device": "io", "coil": 0}}, "pump": {{"device": "io", "coil": 1}},
          "estop": {{"device": "io", "discrete_input": 0}}, "container_present": {{"device": "io", "discrete_input": 1}},
          "clip_height_mm": {{"device": "io", "input_register": 0, "scale": 0.1}},
          "sheet_temp_c": {{"device": "io", "input_register": 3, "scale": 0.1, "signed": true, "absent_value": 32768}}}}}})",
                  host, port),
      "<bench config>");
  tb::SteadyClock clock;
  auto io = td::open_machine(config, clock);

  // A scan reads coils, discrete inputs and input registers (3 requests); the full cycle also refreshes
  // both outputs (2 writes), as a 50 Hz control loop would.
  std::vector<double> scan_ms, cycle_ms;
  scan_ms.reserve(static_cast<std::size_t>(scans));
  cycle_ms.reserve(static_cast<std::size_t>(scans));
  for (int i = 0; i < warmup + scans; ++i) {
    auto t0 = std::chrono::steady_clock::now();
    auto s = io->scan();
    auto t1 = std::chrono::steady_clock::now();
    auto h = io->set_heater(false);
    auto p = io->set_pump(false);
    auto t2 = std::chrono::steady_clock::now();
    if (!s.ok() || !h.ok() || !p.ok()) {
      fmt::print(stderr, "thermoform-scan-bench: {}\n",
                 !s.ok() ? s.error().message : (!h.ok() ? h.error().message : p.error().message));
      return 1;
    }
    if (i >= warmup) {
      scan_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      cycle_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t0).count());
    }
  }
  fmt::print("{} over {} scans\n", io->describe(), scans);
  for (auto [name, v] :
       {std::pair{"scan (3 reads)", &scan_ms}, std::pair{"scan + 2 output writes", &cycle_ms}}) {
    fmt::print("{:<24} p50 {:.3f} ms  p90 {:.3f} ms  p99 {:.3f} ms  max {:.3f} ms\n", name,
               percentile(*v, 0.5), percentile(*v, 0.9), percentile(*v, 0.99),
               *std::max_element(v->begin(), v->end()));
  }
  double p99 = percentile(cycle_ms, 0.99);
  fmt::print("goal p99 < 2 ms for the full cycle: {}\n", p99 < 2.0 ? "met" : "NOT met");
  return 0;
}
