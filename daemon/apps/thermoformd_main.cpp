// thermoformd: the long-running service that plans and forms jobs.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <CLI/CLI.hpp>
#include <asio/io_context.hpp>
#include <asio/signal_set.hpp>
#include <asio/steady_timer.hpp>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>

#include "thermoform/daemon_core/config.hpp"
#include "thermoform/daemon_core/daemon.hpp"
#include "thermoform/daemon_core/drivers_port.hpp"
#include "thermoform/daemon_core/sim_planner.hpp"
#include "thermoform/daemon_core/spool.hpp"
#include "thermoform/daemon_core/version.hpp"
#include "thermoform/drivers/device_config.hpp"

namespace td = thermoform::daemon_core;
namespace tb = thermoform::base;
namespace drv = thermoform::drivers;

namespace {

drv::DeviceConfig device_config(const td::DaemonConfig& config, const std::string& config_name)
{
  if (config.device.is_string()) {
    return drv::load_device_config(config.device.get<std::string>());
  }
  if (config.device.empty()) {
    throw std::runtime_error(config_name + ": device: missing (a device config object or the path of one)");
  }
  return drv::parse_device_config(config.device.dump(), config_name + ": device");
}

}  // namespace

int main(int argc, char** argv)
{
  CLI::App app{"thermoformd: thermoforming job service"};
  app.set_version_flag("--version", td::version_banner());
  std::string config_path = THERMOFORMD_DEFAULT_CONFIG;
  bool check_only = false;
  double time_scale = 0.0;
  std::string socket_override;
  app.add_option("-c,--config", config_path, "configuration file")->capture_default_str();
  app.add_flag("--check-config", check_only, "validate the configuration (and device config) and exit");
  app.add_option("--time-scale", time_scale, "accelerate the clock N times (mock backends only)");
  app.add_option("--socket", socket_override, "listen on this socket instead of the configured one");
  CLI11_PARSE(app, argc, argv);

  // journald adds its own timestamps and levels.
  if (std::getenv("JOURNAL_STREAM") != nullptr) {
    spdlog::set_pattern("%v");
  }
  spdlog::set_default_logger(spdlog::stderr_color_mt("thermoformd"));

  td::DaemonConfig config;
  std::unique_ptr<td::DriversMachinePort> port;
  tb::SteadyClock steady;
  std::unique_ptr<tb::ScaledClock> clock;
  try {
    config = td::load_config(config_path);
    if (time_scale != 0.0) {
      config.time_scale = time_scale;
    }
    if (!socket_override.empty()) {
      config.socket.path = socket_override;
    }
    spdlog::set_level(spdlog::level::from_str(config.log_level));
    const auto devices = device_config(config, config_path);
    if (!std::filesystem::is_directory(config.profiles_dir / "materials")) {
      throw std::runtime_error(config_path + ": profiles_dir: " +
                               (config.profiles_dir / "materials").string() + " is not a directory");
    }
    clock = std::make_unique<tb::ScaledClock>(steady, config.time_scale);
    port = std::make_unique<td::DriversMachinePort>(drv::open_machine(devices, *clock));
    if (config.time_scale != 1.0 && !port->is_simulated()) {
      throw std::runtime_error(config_path + ": time_scale " + std::to_string(config.time_scale) +
                               ": an accelerated clock is allowed only on a mock backend; " +
                               port->describe() + " runs the recipe in real time");
    }
    config.clip = port->clip_limits(config.clip.moved_tolerance_mm);
    if (check_only) {
      std::cout << config_path << ": ok (" << port->describe() << ", socket " << config.socket.path.string()
                << ", state " << config.state_dir.string() << ")\n";
      return 0;
    }
  } catch (const std::exception& e) {
    std::cerr << "thermoformd: " << e.what() << "\n";
    return 2;
  }

  asio::io_context io;
  td::SimPlanner planner(config.profiles_dir);
  std::unique_ptr<td::Daemon> daemon;
  std::unique_ptr<td::Spool> spool;
  try {
    daemon = std::make_unique<td::Daemon>(io, config, *port, *clock, planner);
    daemon->start();
    if (!config.spool_dir.empty()) {
      spool = std::make_unique<td::Spool>(io, config.spool_dir, *daemon);
      spool->start();
    }
  } catch (const std::exception& e) {
    port->all_off();
    spdlog::critical("{}", e.what());
    return 1;
  }

  asio::signal_set signals(io, SIGTERM, SIGINT);
  signals.async_wait([&](const std::error_code& ec, int signal) {
    if (ec) {
      return;
    }
    spdlog::info("signal {}: outputs safe, shutting down", signal);
    ::sd_notify(0, "STOPPING=1");
    if (spool) {
      spool->stop();
    }
    daemon->stop("daemon shutting down (signal)");
    io.stop();
  });

  // WATCHDOG=1 from the event loop itself, and only while the machine thread keeps scanning: if
  // either loop hangs, systemd restarts us.
  asio::steady_timer watchdog(io);
  std::uint64_t watchdog_usec = 0;
  std::uint64_t scans_at_last_pet = 0;
  std::function<void()> pet;
  if (::sd_watchdog_enabled(0, &watchdog_usec) > 0 && watchdog_usec > 0) {
    pet = [&] {
      const auto scans = daemon->machine().snapshot()->scans;
      if (scans != scans_at_last_pet) {
        scans_at_last_pet = scans;
        ::sd_notify(0, "WATCHDOG=1");
      }
      watchdog.expires_after(std::chrono::microseconds(watchdog_usec / 2));
      watchdog.async_wait([&](const std::error_code& ec) {
        if (!ec) {
          pet();
        }
      });
    };
    pet();
  }
  ::sd_notify(0, "READY=1");
  io.run();
  daemon.reset();
  port->all_off();
  return 0;
}
