// thermoform-daemon-bench: the daemon's speed goals, measured (not tests), on the in-process mock or on
// any device config (--device: Modbus TCP to a running thermoform-mockdev, Modbus RTU over a pty).
//   status: machine.status round trip over the socket with N clients, while the machine thread scans
//   estop:  machine.estop over the socket -> the outputs-off command acknowledged by the device
//   estop-input: e-stop pressed at the (in-process mock) device -> the machine loop commands the heater off
// Each prints the machine thread's scan period deviation and scan duration over the run.
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <asio/io_context.hpp>
#include <asio/post.hpp>
#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <random>
#include <thread>
#include <vector>

#include "thermoform/daemon_core/daemon.hpp"
#include "thermoform/daemon_core/drivers_port.hpp"
#include "thermoform/daemon_core/forming.hpp"
#include "thermoform/daemon_core/machine_loop.hpp"
#include "thermoform/daemon_core/rpc_client.hpp"
#include "thermoform/drivers/device_config.hpp"

namespace td = thermoform::daemon_core;
namespace tb = thermoform::base;
namespace drv = thermoform::drivers;
using Clock = std::chrono::steady_clock;

namespace {

class NoPlanner final : public td::PlanningBackend {
 public:
  td::MaterialInfo material(const std::string&) override { return {"h", {}}; }
  td::ProfileCatalog profiles() override { return {}; }  // the benchmark submits no jobs
  td::PlanOutcome plan(const td::JobRecord&, const std::filesystem::path&,
                       const std::function<void(double, const std::string&)>&,
                       const std::atomic<bool>&) override
  {
    throw std::runtime_error("the benchmark does not plan");
  }
};

void print_stats(const std::string& what, std::vector<double> us)
{
  if (us.empty()) {
    fmt::print("{}: no samples\n", what);
    return;
  }
  std::sort(us.begin(), us.end());
  auto pct = [&](double p) { return us[std::min(us.size() - 1, static_cast<std::size_t>(p * us.size()))]; };
  fmt::print("{}: n={} p50={:.1f} us p90={:.1f} us p99={:.1f} us max={:.1f} us\n", what, us.size(), pct(0.5),
             pct(0.9), pct(0.99), us.back());
}

/// CPU time the hypervisor gave to other guests while this VM wanted it ("steal", /proc/stat), in ms
/// summed over CPUs; 0 on bare metal. A few tens of ms of it stall whichever thread was on that CPU and
/// move a 3-second run's p99, so every figure is printed beside it.
double steal_ms()
{
  std::ifstream stat("/proc/stat");
  std::string cpu;
  std::uint64_t field[8] = {};
  stat >> cpu;
  for (auto& f : field) {
    stat >> f;
  }
  if (!stat || cpu != "cpu") {
    return 0.0;
  }
  return static_cast<double>(field[7]) * 1000.0 / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

/// What `run` returns, with the steal (ms) during it.
template <class Run>
auto with_steal(Run&& run)
{
  const double before = steal_ms();
  auto result = run();
  return std::pair{std::move(result), steal_ms() - before};
}

void print_scan_timing(const td::MachineLoop& machine)
{
  const auto t = machine.scan_timing();
  fmt::print(
      "machine thread: {} scans at {} ms; start deviation from the period p50 {:.3f} ms p99 {:.3f} ms max "
      "{:.3f} "
      "ms; scan p99 {:.3f} ms max {:.3f} ms (last {} scans)\n",
      t.scans, t.period_ms, t.p50_deviation_ms, t.p99_deviation_ms, t.max_deviation_ms, t.p99_scan_ms,
      t.max_scan_ms, t.window);
}

/// The machine port of the run, with the instant the device acknowledged "all off" (the e-stop's end).
class TimedPort final : public td::MachinePort {
 public:
  explicit TimedPort(td::MachinePort& inner) : inner_(inner) {}
  td::MachineInputs scan() override { return inner_.scan(); }
  void set_heater(bool on) override
  {
    inner_.set_heater(on);
    if (!on) {
      heater_off_ns = Clock::now().time_since_epoch().count();
    }
  }
  void set_pump(bool on) override { inner_.set_pump(on); }
  void arm_heater_pulse_limit(std::chrono::milliseconds limit) override
  {
    inner_.arm_heater_pulse_limit(limit);
  }
  void all_off() noexcept override
  {
    if (off_started_ns == 0) {
      off_started_ns = Clock::now().time_since_epoch().count();
    }
    inner_.all_off();
    heater_off_ns = Clock::now().time_since_epoch().count();
  }
  void clear_device_faults() override { inner_.clear_device_faults(); }
  void set_scan_interrupt(const std::atomic<bool>* flag) override { inner_.set_scan_interrupt(flag); }
  [[nodiscard]] std::string describe() const override { return inner_.describe(); }
  [[nodiscard]] bool is_simulated() const override { return inner_.is_simulated(); }

  std::atomic<std::int64_t> heater_off_ns{0};   ///< the heater-off write acknowledged
  std::atomic<std::int64_t> off_started_ns{0};  ///< the machine thread had the bus for the outputs-off

 private:
  td::MachinePort& inner_;
};

/// thermoformd in-process on its own socket, over the mock or the device config `device_path`.
struct BenchDaemon {
  std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("tf_bench_" + std::to_string(::getpid()));
  tb::SteadyClock clock;
  std::unique_ptr<td::DriversMachinePort> drivers_port;
  std::unique_ptr<TimedPort> port;
  NoPlanner planner;
  td::DaemonConfig config;
  asio::io_context io;
  std::unique_ptr<td::Daemon> daemon;
  std::thread loop;

  BenchDaemon(const std::string& device_path, double scan_period_ms)
  {
    std::filesystem::create_directories(dir);
    drivers_port = std::make_unique<td::DriversMachinePort>(
        device_path.empty() ? drv::open_default_mock_machine(clock)
                            : drv::open_machine(drv::load_device_config(device_path), clock));
    port = std::make_unique<TimedPort>(*drivers_port);
    config.socket.path = dir / "d.sock";
    config.state_dir = dir / "state";
    config.output_dir = dir / "out";
    config.scan_period_ms = scan_period_ms;
    config.clip = drivers_port->clip_limits(1.0);
    daemon = std::make_unique<td::Daemon>(io, config, *port, clock, planner);
    daemon->start();
    loop = std::thread([this] { io.run(); });
    fmt::print("{}, scan period {} ms\n", port->describe(), scan_period_ms);
  }
  ~BenchDaemon()
  {
    asio::post(io, [this] { daemon->stop(); });
    loop.join();
    daemon.reset();
    std::filesystem::remove_all(dir);
  }
};

/// Gives the calling client thread `nice` (0 leaves it): thermoformd runs at Nice=-10 under its unit.
void lower_this_thread(int nice)
{
  if (nice != 0) {
    (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), nice);
  }
}

Clock::duration polling_interval(double interval_ms)
{
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(interval_ms));
}

/// Calls per client left out of the statistics.
constexpr int warmup_calls = 10;

/// `clients` threads polling machine.status every `interval_ms` (0: back to back) until `stop`, or
/// `calls` times each when calls > 0. Returns the round trips in us, without each client's first
/// warmup_calls.
/// `client_nice`: the client threads' nice value. thermoformd runs at Nice=-10
/// (systemd/thermoformd.service) and its clients at 0, so 10 gives the in-process daemon the same lead.
std::vector<double> poll_status(const std::filesystem::path& socket, int clients, int calls,
                                double interval_ms, const std::atomic<bool>& stop, int client_nice)
{
  std::vector<std::vector<double>> samples(static_cast<std::size_t>(clients));
  std::vector<std::thread> threads;
  std::atomic<int> ready{0};
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      lower_this_thread(client_nice);
      td::RpcClient client(socket);
      ++ready;
      while (ready < clients) {
        std::this_thread::yield();
      }
      // Paced clients (a status display polling) start at staggered phases so
      // that the load is spread like independent pollers, not a synchronised burst.
      const auto interval = polling_interval(interval_ms);
      auto next = Clock::now() + interval * c / std::max(clients, 1);
      for (int i = 0; (calls > 0 && i < calls + warmup_calls) || (calls == 0 && !stop); ++i) {
        if (interval_ms > 0) {
          std::this_thread::sleep_until(next);
          next += interval;
        }
        const auto t0 = Clock::now();
        (void)client.call("machine.status");
        if (i >= warmup_calls) {  // the first calls meet 63 other connections being accepted
          samples[static_cast<std::size_t>(c)].push_back(
              std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
        }
      }
    });
  }
  for (auto& t : threads) {
    t.join();
  }
  std::vector<double> all;
  for (const auto& s : samples) {
    all.insert(all.end(), s.begin(), s.end());
  }
  return all;
}

/// The same load from one thread: `clients` connections multiplexed with poll(2), each sending
/// machine.status every `interval_ms` at staggered phases, `calls` times (plus the warm-up). One thread
/// with many connections is how a dashboard or a bridge polls (thermoform-web is one); it takes the 63
/// other client threads' scheduling out of each round trip, so the figure is the daemon's answer time
/// plus one wake-up of the client. Returns the round trips in us, without each connection's warm-up.
std::vector<double> poll_status_multiplexed(const std::filesystem::path& socket, int clients, int calls,
                                            double interval_ms, int client_nice)
{
  lower_this_thread(client_nice);
  struct Connection {
    std::unique_ptr<td::RpcClient> client;
    Clock::time_point next_send;
    Clock::time_point sent;
    bool waiting = false;
    int done = 0;
  };
  const auto interval = polling_interval(interval_ms);
  std::vector<Connection> connections(static_cast<std::size_t>(clients));
  for (auto& c : connections) {
    c.client = std::make_unique<td::RpcClient>(socket);
  }
  const auto start = Clock::now();
  for (int c = 0; c < clients; ++c) {
    connections[static_cast<std::size_t>(c)].next_send = start + interval * c / std::max(clients, 1);
  }
  const std::string request =
      thermoform::protocol::make_request(1, "machine.status", thermoform::protocol::Json::object());
  const int per_connection = calls + warmup_calls;
  std::vector<double> samples;
  std::vector<pollfd> fds(connections.size());
  int finished = 0;
  while (finished < clients) {
    auto now = Clock::now();
    auto wake = Clock::time_point::max();
    for (std::size_t i = 0; i < connections.size(); ++i) {
      auto& c = connections[i];
      if (!c.waiting && c.done < per_connection && c.next_send <= now) {
        c.client->send_raw(request);
        c.sent = Clock::now();
        c.waiting = true;
        c.next_send += interval;
      }
      if (!c.waiting && c.done < per_connection) {
        wake = std::min(wake, c.next_send);
      }
      fds[i] = pollfd{c.client->fd(), static_cast<short>(c.waiting ? POLLIN : 0), 0};
    }
    now = Clock::now();
    const auto wait =
        wake == Clock::time_point::max()
            ? std::chrono::nanoseconds(std::chrono::seconds(1))
            : std::chrono::duration_cast<std::chrono::nanoseconds>(std::max(wake - now, Clock::duration{0}));
    const timespec timeout{static_cast<time_t>(wait.count() / 1'000'000'000),
                           static_cast<long>(wait.count() % 1'000'000'000)};
    const int ready = ::ppoll(fds.data(), fds.size(), &timeout, nullptr);
    if (ready < 0 && errno != EINTR) {
      throw std::runtime_error(std::string("poll: ") + std::strerror(errno));
    }
    for (std::size_t i = 0; ready > 0 && i < connections.size(); ++i) {
      auto& c = connections[i];
      if (!c.waiting || (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) == 0) {
        continue;
      }
      const auto line = c.client->read_line(std::chrono::milliseconds(0));
      if (!line) {
        continue;
      }
      const auto received = Clock::now();
      if (c.done >= warmup_calls) {
        samples.push_back(std::chrono::duration<double, std::micro>(received - c.sent).count());
      }
      c.waiting = false;
      if (++c.done == per_connection) {
        ++finished;
      }
    }
  }
  return samples;
}

/// The reference server (reference_status_server.py) as a child process on `socket`, answering with
/// `result`; killed and reaped when this goes out of scope.
class ReferenceServer {
 public:
  ReferenceServer(const std::filesystem::path& socket, const std::filesystem::path& result_file)
  {
    const std::string script = THERMOFORM_REFERENCE_STATUS_SERVER;
    const std::string socket_arg = socket.string();
    const std::string result_arg = result_file.string();
    std::vector<char*> argv{const_cast<char*>("python3"),
                            const_cast<char*>(script.c_str()),
                            const_cast<char*>("--socket"),
                            const_cast<char*>(socket_arg.c_str()),
                            const_cast<char*>("--result-file"),
                            const_cast<char*>(result_arg.c_str()),
                            nullptr};
    if (::posix_spawnp(&pid_, "python3", nullptr, nullptr, argv.data(), environ) != 0) {
      throw std::runtime_error("cannot start python3 " + script);
    }
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (!std::filesystem::exists(socket)) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = 0;
        throw std::runtime_error(script + " exited before listening on " + socket_arg);
      }
      if (Clock::now() > deadline) {
        throw std::runtime_error(script + " did not listen on " + socket_arg + " within 10 s");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  ~ReferenceServer()
  {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }
  ReferenceServer(const ReferenceServer&) = delete;
  ReferenceServer& operator=(const ReferenceServer&) = delete;

 private:
  pid_t pid_ = 0;
};

int bench_status(const std::string& device, double scan_period_ms, int clients, int calls, double interval_ms,
                 int reference_rounds, int client_nice, bool one_client_thread)
{
  BenchDaemon bench(device, scan_period_ms);
  std::atomic<bool> stop{false};
  if (one_client_thread && interval_ms <= 0) {
    throw std::runtime_error("--one-client-thread needs --interval-ms above 0");
  }
  const std::string load =
      (interval_ms > 0 ? fmt::format("{} clients each polling every {} ms", clients, interval_ms)
                       : fmt::format("{} concurrent clients back to back", clients)) +
      (one_client_thread ? ", one client thread" : ", a thread per client");
  auto poll = [&](const std::filesystem::path& socket) {
    return one_client_thread ? poll_status_multiplexed(socket, clients, calls, interval_ms, client_nice)
                             : poll_status(socket, clients, calls, interval_ms, stop, client_nice);
  };
  if (reference_rounds == 0) {
    const auto [all, steal] = with_steal([&] { return poll(bench.config.socket.path); });
    print_stats("machine.status round trip, " + load, all);
    fmt::print("steal during the run: {:.0f} ms\n", steal);
    print_scan_timing(bench.daemon->machine());
    return 0;
  }
  // The same clients against thermoformd and against the reference server, alternately, so both
  // meet the same load on this shared machine; the reference sends thermoformd's own status.
  const std::filesystem::path result_file = bench.dir / "status.json";
  {
    td::RpcClient client(bench.config.socket.path);
    std::ofstream(result_file) << client.call("machine.status").dump();
  }
  ReferenceServer reference(bench.dir / "reference.sock", result_file);
  std::vector<double> daemon_us;
  std::vector<double> reference_us;
  double daemon_steal = 0.0;
  double reference_steal = 0.0;
  for (int round = 0; round < reference_rounds; ++round) {
    const auto [d, d_steal] = with_steal([&] { return poll(bench.config.socket.path); });
    daemon_us.insert(daemon_us.end(), d.begin(), d.end());
    daemon_steal += d_steal;
    const auto [r, r_steal] = with_steal([&] { return poll(bench.dir / "reference.sock"); });
    reference_us.insert(reference_us.end(), r.begin(), r.end());
    reference_steal += r_steal;
  }
  const std::string rounds = fmt::format(", {} alternating rounds", reference_rounds);
  print_stats("machine.status round trip, thermoformd, " + load + rounds, daemon_us);
  print_stats("machine.status round trip, reference asyncio server (one Python thread), " + load + rounds,
              reference_us);
  fmt::print("steal during the rounds: thermoformd {:.0f} ms, reference {:.0f} ms\n", daemon_steal,
             reference_steal);
  print_scan_timing(bench.daemon->machine());
  return 0;
}

int bench_estop(const std::string& device, double scan_period_ms, int runs, int clients, double interval_ms,
                int client_nice)
{
  BenchDaemon bench(device, scan_period_ms);
  std::atomic<bool> stop{false};
  std::vector<double> status_us;
  std::thread pollers;
  if (clients > 0) {
    pollers = std::thread([&] {
      status_us = poll_status(bench.config.socket.path, clients, 0, interval_ms, stop, client_nice);
    });
  }
  td::RpcClient client(bench.config.socket.path);
  std::mt19937 random(42);
  std::uniform_int_distribution<int> phase_us(0, static_cast<int>(scan_period_ms * 1000));
  std::vector<double> to_device;
  std::vector<double> to_bus;
  std::vector<double> to_reply;
  const double steal_before = steal_ms();
  for (int r = 0; r < runs; ++r) {
    (void)client.call("machine.reset");
    std::this_thread::sleep_for(std::chrono::milliseconds(10) + std::chrono::microseconds(phase_us(random)));
    bench.port->heater_off_ns = 0;
    bench.port->off_started_ns = 0;
    const auto sent = Clock::now();
    (void)client.call("machine.estop");
    const auto replied = Clock::now();
    while (bench.port->heater_off_ns == 0) {
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
    to_device.push_back(static_cast<double>(bench.port->heater_off_ns - sent.time_since_epoch().count()) /
                        1000.0);
    to_bus.push_back(static_cast<double>(bench.port->off_started_ns - sent.time_since_epoch().count()) /
                     1000.0);
    to_reply.push_back(std::chrono::duration<double, std::micro>(replied - sent).count());
  }
  stop = true;
  if (pollers.joinable()) {
    pollers.join();
  }
  const std::string load =
      clients > 0 ? fmt::format(", {} clients polling every {} ms", clients, interval_ms) : "";
  print_stats("machine.estop sent -> the machine thread writes the outputs off (the bus is free)" + load,
              to_bus);
  print_stats("machine.estop sent -> outputs off acknowledged by the device" + load, to_device);
  print_stats("machine.estop round trip (the reply follows the outputs off)" + load, to_reply);
  fmt::print("steal during the run: {:.0f} ms\n", steal_ms() - steal_before);
  if (clients > 0) {
    print_stats("machine.status round trip meanwhile", status_us);
  }
  print_scan_timing(bench.daemon->machine());
  return 0;
}

int bench_estop_input(int runs, double scan_period_ms)
{
  tb::SteadyClock clock;
  td::DriversMachinePort drivers_port(drv::open_default_mock_machine(clock));
  TimedPort port(drivers_port);
  // The daemon's machine loop with nothing behind it: its hand-overs run in place.
  td::MachineLoop machine(port, clock, drivers_port.clip_limits(1.0), {}, 600.0, scan_period_ms,
                          [](const std::function<void()>& fn) { fn(); });
  machine.start();
  std::mt19937 random(42);
  std::uniform_int_distribution<int> jitter_us(0, static_cast<int>(scan_period_ms * 1000));
  std::vector<double> latencies;
  auto& former = drivers_port.mock()->former();
  for (int r = 0; r < runs; ++r) {
    std::promise<std::optional<std::string>> started;
    auto result = started.get_future();
    machine.submit([&](td::FormingController& controller) {
      (void)controller.reset();
      auto why = controller.start("bench", td::HeatRecipe{600.0, 20.0, 30.0});
      if (!why) {
        why = controller.confirm("bench", "sheet_loaded");
      }
      port.heater_off_ns = 0;
      started.set_value(why);
    });
    if (auto why = result.get()) {
      fmt::print(stderr, "start refused: {}\n", *why);
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20) + std::chrono::microseconds(jitter_us(random)));
    const auto pressed = Clock::now();
    former.set_estop(true);
    while (port.heater_off_ns == 0) {
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
    latencies.push_back(static_cast<double>(port.heater_off_ns - pressed.time_since_epoch().count()) /
                        1000.0);
    former.set_estop(false);
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(2 * scan_period_ms)));
  }
  print_stats(fmt::format("e-stop at the device -> machine loop commands heater off, scan period {} ms",
                          scan_period_ms),
              latencies);
  print_scan_timing(machine);
  machine.stop("bench done");
  return 0;
}

}  // namespace

int main(int argc, char** argv)
{
  CLI::App app{"thermoform-daemon-bench: socket round trip and e-stop reaction of thermoformd"};
  int clients = 64;
  int calls = 200;
  int runs = 200;
  double interval_ms = 0.0;
  double scan_period_ms = td::DaemonConfig{}.scan_period_ms;
  std::string device;
  app.require_subcommand(1);
  app.add_option("--device", device, "a device config (docs/drivers.md); default: the in-process mock");
  app.add_option("--scan-period-ms", scan_period_ms)->capture_default_str();
  int client_nice = 0;
  app.add_option("--client-nice", client_nice,
                 "nice value of the polling client threads (10: the daemon's lead under its systemd unit)")
      ->capture_default_str()
      ->check(CLI::Range(0, 19));
  auto* status = app.add_subcommand("status", "machine.status round trip with concurrent clients");
  status->add_option("--clients", clients)->capture_default_str();
  status->add_option("--calls", calls, "calls per client")->capture_default_str();
  status
      ->add_option("--interval-ms", interval_ms,
                   "each client polls at this interval (0: back to back, which measures saturation)")
      ->capture_default_str();
  int reference_rounds = 0;
  status
      ->add_option("--reference-rounds", reference_rounds,
                   "alternate this many rounds against thermoformd and a single-threaded Python asyncio "
                   "server answering the same status (0: thermoformd only)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  bool one_client_thread = false;
  status->add_flag("--one-client-thread", one_client_thread,
                   "multiplex the clients' connections on one thread (as one dashboard process would) "
                   "instead of a thread per client");
  auto* estop = app.add_subcommand("estop", "machine.estop over the socket -> outputs off at the device");
  int estop_clients = 0;
  double estop_interval_ms = 10.0;
  estop->add_option("--runs", runs)->capture_default_str();
  estop->add_option("--clients", estop_clients, "clients polling machine.status meanwhile")
      ->capture_default_str();
  estop->add_option("--interval-ms", estop_interval_ms, "their polling interval")->capture_default_str();
  auto* estop_input = app.add_subcommand("estop-input", "e-stop input at the mock -> heater off command");
  estop_input->add_option("--runs", runs)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);
  try {
    if (status->parsed()) {
      return bench_status(device, scan_period_ms, clients, calls, interval_ms, reference_rounds, client_nice,
                          one_client_thread);
    }
    if (estop->parsed()) {
      return bench_estop(device, scan_period_ms, runs, estop_clients, estop_interval_ms, client_nice);
    }
    return bench_estop_input(runs, scan_period_ms);
  } catch (const std::exception& e) {
    fmt::print(stderr, "thermoform-daemon-bench: {}\n", e.what());
    return 1;
  }
}
