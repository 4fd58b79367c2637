#pragma once
// An in-process thermoformd on a temporary socket, over the fake machine and a fake planner.

#include <sys/resource.h>
#include <unistd.h>

#include <asio/io_context.hpp>
#include <asio/post.hpp>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <thread>

#include "thermoform/daemon_core/daemon.hpp"
#include "thermoform/daemon_core/rpc_client.hpp"

#include "fake_machine.hpp"

namespace thermoform::daemon_core::testing {

/// Plans by writing small files; the material's hash and recipe can be changed by the test.
class FakePlanner final : public PlanningBackend {
 public:
  std::atomic<bool> block{false};  ///< plan() waits while true (for cancel-while-planning)
  std::mutex mutex;
  std::string hash = "hash-1";
  HeatRecipe recipe{0.3, 5.0, 0.1};
  nlohmann::json findings = nlohmann::json::array();  ///< the plan's formability findings
  std::atomic<int> plan_nice{-100};                   ///< the planning thread's nice value in plan()

  MaterialInfo material(const std::string& name) override
  {
    if (name != "pvc") {
      throw std::runtime_error("no material profile \"" + name + "\"");
    }
    std::lock_guard lock(mutex);
    return {hash, recipe};
  }
  /// pvc (with the test's recipe and hash), one machine, and one profile that does not load.
  ProfileCatalog profiles() override
  {
    std::lock_guard lock(mutex);
    ProfileCatalog catalog;
    catalog.materials.push_back({"pvc", 0.5, recipe, hash});
    catalog.machines.push_back({"bench-former", 110.0, 100.0, 130.0, 120.0, 50.0});
    catalog.problems.push_back({"materials/broken.json", "materials/broken.json: schema: missing"});
    return catalog;
  }
  PlanOutcome plan(const JobRecord& job, const std::filesystem::path& out_dir,
                   const std::function<void(double, const std::string&)>& progress,
                   const std::atomic<bool>& cancel) override
  {
    while (block && !cancel) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (cancel) {
      throw std::runtime_error("cancelled");
    }
    plan_nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
    progress(0.5, "halfway");
    std::filesystem::create_directories(out_dir);
    std::ofstream(out_dir / "pattern.pdf") << "%PDF-1.4\n";
    progress(1.0, "done");
    PlanOutcome outcome;
    outcome.material_hash = material(job.spec.material).content_hash;
    outcome.outputs = {{"pattern_pdf", (out_dir / "pattern.pdf").string()}};
    std::lock_guard lock(mutex);
    outcome.findings = findings;
    return outcome;
  }
};

class DaemonFixture {
 public:
  std::filesystem::path dir;
  FakeMachine machine;
  base::SteadyClock clock;
  FakePlanner planner;
  DaemonConfig config;
  asio::io_context io;
  std::unique_ptr<Daemon> daemon;
  std::thread loop;

  explicit DaemonFixture(const std::string& name, std::size_t max_queue_bytes = std::size_t{4} << 20)
  {
    dir = std::filesystem::temp_directory_path() / ("tfd_" + std::to_string(::getpid()) + "_" + name);
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir / "models");
    std::ofstream(dir / "models" / "m.stl") << "solid m\nendsolid m\n";
    config.socket.path = dir / "d.sock";
    config.socket.max_queue_bytes = max_queue_bytes;
    config.state_dir = dir / "state";
    config.output_dir = dir / "out";
    config.allowed_roots = {dir};
    config.scan_period_ms = 2.0;
  }

  void start()
  {
    daemon = std::make_unique<Daemon>(io, config, machine, clock, planner);
    daemon->start();
    loop = std::thread([this] {
      auto guard = asio::make_work_guard(io);
      io.run();
    });
  }

  /// Runs fn on the event loop and waits for it (the store and the server belong to that thread).
  template <typename F>
  auto on_loop(F fn) -> decltype(fn())
  {
    std::packaged_task<decltype(fn())()> task(std::move(fn));
    auto future = task.get_future();
    asio::post(io, [&task] { task(); });
    return future.get();
  }

  /// Runs fn on the machine thread between scans and waits for it (the fake machine belongs to it).
  template <typename F>
  auto on_machine(F fn) -> decltype(fn())
  {
    std::packaged_task<decltype(fn())()> task(std::move(fn));
    auto future = task.get_future();
    daemon->machine().submit([&task](FormingController&) { task(); });
    return future.get();
  }

  void stop()
  {
    if (daemon) {
      on_loop([this] { daemon->stop(); });
      io.stop();
      loop.join();
      daemon.reset();
    }
  }

  ~DaemonFixture()
  {
    stop();
    std::filesystem::remove_all(dir);
  }

  [[nodiscard]] std::unique_ptr<RpcClient> client() const
  {
    return std::make_unique<RpcClient>(config.socket.path);
  }

  protocol::Json job_object() const
  {
    return {{"model", "models/m.stl"}, {"material", "pvc"}, {"machine", "test"}};
  }

  /// Waits until job `id` reaches `state` (polling job.get), or fails after timeout.
  bool wait_state(RpcClient& c, const std::string& id, const std::string& state,
                  std::chrono::milliseconds timeout = std::chrono::seconds(10))
  {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      if (c.call("job.get", {{"id", id}})["state"] == state) {
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
};

}  // namespace thermoform::daemon_core::testing
