// thermoform-daemon-bench: the daemon's two speed goals, measured (not tests).
//   status: machine.status round trip over the socket with N concurrent clients (goal p99 < 1 ms)
//   estop:  e-stop pressed at the (in-process mock) device -> the daemon commands the heater off,
//           at the default scan period (goal p99 < 50 ms)
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <asio/io_context.hpp>
#include <atomic>
#include <filesystem>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include "thermoform/daemon_core/daemon.hpp"
#include "thermoform/daemon_core/drivers_port.hpp"
#include "thermoform/daemon_core/forming.hpp"
#include "thermoform/daemon_core/rpc_client.hpp"

namespace td = thermoform::daemon_core;
namespace tb = thermoform::base;
namespace drv = thermoform::drivers;
using Clock = std::chrono::steady_clock;

namespace {

class NoPlanner final : public td::PlanningBackend {
 public:
  td::MaterialInfo material(const std::string&) override { return {"h", {}}; }
  td::PlanOutcome plan(const td::JobRecord&, const std::filesystem::path&,
                       const std::function<void(double, const std::string&)>&,
                       const std::atomic<bool>&) override
  {
    throw std::runtime_error("the benchmark does not plan");
  }
};

void print_stats(const std::string& what, std::vector<double> us)
{
  std::sort(us.begin(), us.end());
  auto pct = [&](double p) { return us[std::min(us.size() - 1, static_cast<std::size_t>(p * us.size()))]; };
  fmt::print("{}: n={} p50={:.1f} us p90={:.1f} us p99={:.1f} us max={:.1f} us\n", what, us.size(), pct(0.5),
             pct(0.9), pct(0.99), us.back());
}

int bench_status(int clients, int calls, double interval_ms)
{
  const auto dir = std::filesystem::temp_directory_path() / ("tf_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  tb::SteadyClock clock;
  td::DriversMachinePort port(drv::open_default_mock_machine(clock));
  NoPlanner planner;
  td::DaemonConfig config;
  config.socket.path = dir / "d.sock";
  config.state_dir = dir / "state";
  config.output_dir = dir / "out";
  config.clip = port.clip_limits(1.0);
  asio::io_context io;
  td::Daemon daemon(io, config, port, clock, planner);
  daemon.start();
  std::thread loop([&] { io.run(); });
  std::vector<std::vector<double>> samples(clients);
  std::vector<std::thread> threads;
  std::atomic<int> ready{0};
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      td::RpcClient client(config.socket.path);
      ++ready;
      while (ready < clients) {
        std::this_thread::yield();
      }
      // Paced clients (a status display polling) start at staggered phases so
      // that the load is spread like independent pollers, not a synchronised burst.
      const auto interval =
          std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(interval_ms));
      auto next = Clock::now() + interval * c / std::max(clients, 1);
      for (int i = 0; i < calls; ++i) {
        if (interval_ms > 0) {
          std::this_thread::sleep_until(next);
          next += interval;
        }
        const auto t0 = Clock::now();
        (void)client.call("machine.status");
        samples[c].push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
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
  print_stats(interval_ms > 0
                  ? fmt::format("machine.status round trip, {} clients each polling every {} ms", clients,
                                interval_ms)
                  : fmt::format("machine.status round trip, {} concurrent clients back to back", clients),
              all);
  asio::post(io, [&] { daemon.stop(); });
  loop.join();
  std::filesystem::remove_all(dir);
  return 0;
}

int bench_estop(int runs, double scan_period_ms)
{
  tb::SteadyClock clock;
  td::DriversMachinePort port(drv::open_default_mock_machine(clock));
  std::mutex mutex;
  std::atomic<std::int64_t> heater_off_ns{0};
  td::FormingEvents events;
  events.output_changed = [&](const std::string& output, bool on, tb::TimePoint) {
    if (output == "heater" && !on) {
      heater_off_ns = Clock::now().time_since_epoch().count();
    }
  };
  td::FormingController controller(port, clock, port.clip_limits(1.0), events);
  controller.drive_safe();
  controller.tick();
  std::atomic<bool> running{true};
  // The daemon's scan loop: a fixed period, as thermoformd's timer.
  std::thread loop([&] {
    auto next = Clock::now();
    while (running) {
      {
        std::lock_guard lock(mutex);
        controller.tick();
      }
      next += std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double, std::milli>(scan_period_ms));
      std::this_thread::sleep_until(next);
    }
  });
  std::mt19937 random(42);
  std::uniform_int_distribution<int> jitter_us(0, static_cast<int>(scan_period_ms * 1000));
  std::vector<double> latencies;
  auto& former = port.mock()->former();
  for (int r = 0; r < runs; ++r) {
    {
      std::lock_guard lock(mutex);
      (void)controller.reset();
      if (auto why = controller.start("bench", td::HeatRecipe{600.0, 20.0, 30.0})) {
        fmt::print(stderr, "start refused: {}\n", *why);
        running = false;
        loop.join();
        return 1;
      }
      (void)controller.confirm("bench", "sheet_loaded");
      heater_off_ns = 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20) + std::chrono::microseconds(jitter_us(random)));
    const auto pressed = Clock::now();
    former.set_estop(true);
    while (heater_off_ns == 0) {
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
    latencies.push_back(static_cast<double>(heater_off_ns - pressed.time_since_epoch().count()) / 1000.0);
    former.set_estop(false);
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(2 * scan_period_ms)));
  }
  running = false;
  loop.join();
  print_stats(
      fmt::format("e-stop at the device -> daemon commands heater off, scan period {} ms", scan_period_ms),
      latencies);
  return 0;
}

}  // namespace

int main(int argc, char** argv)
{
  CLI::App app{"thermoform-daemon-bench: socket round trip and e-stop reaction of thermoformd"};
  int clients = 64;
  int calls = 200;
  int runs = 200;
  double scan_period_ms = td::DaemonConfig{}.scan_period_ms;
  app.require_subcommand(1);
  auto* status = app.add_subcommand("status", "machine.status round trip with concurrent clients");
  status->add_option("--clients", clients)->capture_default_str();
  status->add_option("--calls", calls, "calls per client")->capture_default_str();
  double interval_ms = 0.0;
  status
      ->add_option("--interval-ms", interval_ms,
                   "each client polls at this interval (0: back to back, which measures saturation)")
      ->capture_default_str();
  auto* estop = app.add_subcommand("estop", "e-stop input -> heater off command latency");
  estop->add_option("--runs", runs)->capture_default_str();
  estop->add_option("--scan-period-ms", scan_period_ms)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);
  if (status->parsed()) {
    return bench_status(clients, calls, interval_ms);
  }
  return bench_estop(runs, scan_period_ms);
}
