// kill -9 of the real thermoformd (against thermoform-mockdev over Modbus TCP) at random moments while
// jobs arrive on the socket and in the spool, while one plans and while one forms; after each kill the
// store on disk is checked with SQLite itself, then the daemon restarts and must have lost nothing it
// accepted, taken no spool file twice, interrupted the forming job and left the heater off.
//
// THERMOFORM_KILL_CYCLES (default 40, about 90 s) and THERMOFORM_KILL_SEED (default: random, printed);
// `tools/soak --kills 100` runs the hundred in a row.
#include <atomic>
#include <map>
#include <mutex>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "thermoform/daemon_core/rpc_client.hpp"

#include "support/machine_rig.hpp"
#include "support/store_probe.hpp"

using namespace thermoform::daemon_core::testing;
using nlohmann::json;
using thermoform::daemon_core::ConnectionError;
using thermoform::daemon_core::RpcClient;
using namespace std::chrono_literals;

namespace {

unsigned env_or(const char* name, unsigned fallback)
{
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? static_cast<unsigned>(std::stoul(v)) : fallback;
}

/// Submissions from outside while the daemon lives and dies: job.submit on the socket and files
/// renamed into spool/incoming/, each job tagged with a unique name.
class Submitters {
 public:
  Submitters(const MachineRig& rig, fs::path incoming) : rig_(rig), incoming_(std::move(incoming)) {}
  ~Submitters() { stop(); }

  void start()
  {
    running_ = true;
    socket_thread_ = std::thread([this] { socket_loop(); });
    spool_thread_ = std::thread([this] { spool_loop(); });
  }
  void stop()
  {
    running_ = false;
    if (socket_thread_.joinable()) {
      socket_thread_.join();
    }
    if (spool_thread_.joinable()) {
      spool_thread_.join();
    }
  }

  std::mutex mutex;
  std::map<std::string, std::string> acknowledged;  ///< tag -> job id the daemon answered with
  std::set<std::string> unanswered;                 ///< tags sent without an answer (may or may not exist)
  std::set<std::string> spooled;                    ///< tags whose file was renamed into incoming/

 private:
  void socket_loop()
  {
    std::unique_ptr<RpcClient> client;
    for (int k = 0; running_; ++k) {
      const std::string tag = fmt_tag("sock", k);
      try {
        if (!client) {
          client = std::make_unique<RpcClient>(rig_.socket());
        }
        auto job = coarse_tile_job(rig_.src);
        job["name"] = tag;
        {
          std::lock_guard lock(mutex);
          unanswered.insert(tag);
        }
        const auto result = client->call("job.submit", json{{"job", job}}, 2s);
        std::lock_guard lock(mutex);
        unanswered.erase(tag);
        acknowledged[tag] = result["id"].get<std::string>();
      } catch (const std::exception&) {
        client.reset();  // the daemon died (or is not up yet): reconnect on the next round
      }
      std::this_thread::sleep_for(25ms);
    }
  }

  void spool_loop()
  {
    for (int k = 0; running_; ++k) {
      const std::string tag = fmt_tag("spool", k);
      auto job = coarse_tile_job(rig_.src);
      job["name"] = tag;
      const fs::path temp = incoming_ / ("." + tag + ".tmp");
      std::ofstream(temp) << job.dump();
      {
        std::lock_guard lock(mutex);
        fs::rename(temp, incoming_ / (tag + ".json"));
        spooled.insert(tag);
      }
      std::this_thread::sleep_for(40ms);
    }
  }

  std::string fmt_tag(const char* kind, int k) const
  {
    return std::string(kind) + "-" + std::to_string(round) + "-" + std::to_string(k);
  }

 public:
  int round = 0;  ///< set before start(): tags stay unique across cycles

 private:
  const MachineRig& rig_;
  fs::path incoming_;
  std::atomic<bool> running_{false};
  std::thread socket_thread_;
  std::thread spool_thread_;
};

std::string job_state(RpcClient& client, const std::string& id)
{
  return client.call("job.get", json{{"id", id}})["state"].get<std::string>();
}

/// Polls job.get until the job is `state` (true) or final/timeout (false).
bool wait_job(RpcClient& client, const std::string& id, const std::string& state,
              std::chrono::seconds timeout)
{
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    const auto now = job_state(client, id);
    if (now == state) {
      return true;
    }
    if (now == "failed" || now == "cancelled" || now == "interrupted" || now == "done") {
      return false;
    }
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

}  // namespace

TEST(StorageKill, KillNineDuringSubmissionPlanningAndFormingLosesNothing)
{
  MachineRig rig("killnine", 2.0, 1.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoform-mockdev, thermoformd or thermoformctl not built";
  }
  const unsigned cycles = env_or("THERMOFORM_KILL_CYCLES", 40);
  const unsigned seed = env_or("THERMOFORM_KILL_SEED", std::random_device{}());
  std::cout << "kill -9 cycles " << cycles << ", seed " << seed << " (THERMOFORM_KILL_SEED=" << seed
            << " repeats the run)\n";
  std::mt19937 random(seed);
  const fs::path spool = rig.dir / "spool";
  fs::create_directories(spool / "incoming");
  rig.daemon_options["spool_dir"] = spool.string();
  ASSERT_TRUE(rig.start_mockdev()) << slurp(rig.dir / "mockdev.log");
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");

  // One coarse plan end to end sets the planning phase's kill window.
  double plan_seconds = 0.0;
  {
    RpcClient client(rig.socket());
    const auto started = std::chrono::steady_clock::now();
    const auto id =
        client.call("job.submit", json{{"job", coarse_tile_job(rig.src)}})["id"].get<std::string>();
    ASSERT_TRUE(wait_job(client, id, "planned", 300s)) << slurp(rig.dir / "thermoformd.log");
    plan_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    std::cout << "one coarse plan: " << plan_seconds << " s\n";
  }

  std::map<std::string, int> kills_by_phase;
  int killed_while_forming = 0;
  const std::array<const char*, 3> phases = {"submission", "planning", "forming"};
  for (unsigned cycle = 0; cycle < cycles; ++cycle) {
    const std::string phase = phases[cycle % phases.size()];
    SCOPED_TRACE("cycle " + std::to_string(cycle) + " (" + phase + "), seed " + std::to_string(seed));
    Submitters submitters(rig, spool / "incoming");
    submitters.round = static_cast<int>(cycle);
    double kill_after_s = 0.0;
    {
      RpcClient client(rig.socket());
      if (phase == "submission") {
        kill_after_s = std::uniform_real_distribution<double>(0.0, 0.5)(random);
        submitters.start();
      } else if (phase == "planning") {
        const auto id =
            client.call("job.submit", json{{"job", coarse_tile_job(rig.src)}})["id"].get<std::string>();
        ASSERT_TRUE(wait_job(client, id, "planning", 30s));
        submitters.start();
        kill_after_s = std::uniform_real_distribution<double>(0.0, plan_seconds)(random);
      } else {
        const auto id =
            client.call("job.submit", json{{"job", coarse_tile_job(rig.src)}})["id"].get<std::string>();
        ASSERT_TRUE(wait_job(client, id, "planned", 300s)) << slurp(rig.dir / "thermoformd.log");
        // The machine as the operator leaves it for the next sheet: latch cleared, clip down, no container.
        const auto operator_idle_by = std::chrono::steady_clock::now() + 10s;
        while (json::parse(rig.mock("state"))["operator_busy"] == true &&
               std::chrono::steady_clock::now() < operator_idle_by) {
          std::this_thread::sleep_for(50ms);
        }
        EXPECT_EQ(rig.mock("container out"), "ok");
        EXPECT_EQ(rig.mock("jump-clip 0"), "ok");
        const auto seen_by = std::chrono::steady_clock::now() + 5s;
        for (;;) {
          const auto inputs = client.call("machine.status")["inputs"];
          if ((inputs["container_present"] == false && inputs["clip_height_mm"].get<double>() < 1.0) ||
              std::chrono::steady_clock::now() > seen_by) {
            break;
          }
          std::this_thread::sleep_for(20ms);
        }
        // A restart after a kill while heating finds the device's watchdog cut latched: the preflight
        // names it and machine.reset clears it, then the operator confirms again.
        for (int attempt = 0;; ++attempt) {
          try {
            if (client.call("job.get", json{{"id", id}})["state"] == "planned") {
              client.call("job.form", json{{"id", id}, {"acknowledge_warnings", true}});
            }
            client.call("operator.confirm", json{{"id", id}, {"step", "sheet_loaded"}});
            break;
          } catch (const thermoform::protocol::RpcError& e) {
            ASSERT_LT(attempt, 5) << "forming does not start: " << e.what();
            try {
              client.call("machine.reset");
            } catch (const thermoform::protocol::RpcError&) {
              // not yet safe: the next attempt says so
            }
            std::this_thread::sleep_for(100ms);
          }
        }
        submitters.start();
        kill_after_s = std::uniform_real_distribution<double>(0.0, 4.5)(random);
      }
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(kill_after_s));
    rig.daemon->stop(SIGKILL);
    submitters.stop();
    ++kills_by_phase[phase];

    // What the killed daemon left on disk, before anything opens it again.
    std::vector<StoredJob> at_kill;
    {
      StoreProbe store(rig.dir / "state" / "jobs.db");
      ASSERT_EQ(store.integrity_check(), "ok");
      at_kill = store.jobs();
    }
    std::map<std::string, std::vector<StoredJob>> by_name;
    std::set<std::string> ids, forming;
    for (const auto& j : at_kill) {
      by_name[j.name].push_back(j);
      ids.insert(j.id);
      if (j.state == "forming") {
        forming.insert(j.id);
      }
    }
    killed_while_forming += forming.empty() ? 0 : 1;
    for (const auto& [tag, id] : submitters.acknowledged) {
      ASSERT_EQ(by_name[tag].size(), 1U) << "acknowledged job " << id << " (" << tag << ") after kill -9";
      EXPECT_EQ(by_name[tag][0].id, id);
    }
    for (const auto& tag : submitters.unanswered) {
      EXPECT_LE(by_name[tag].size(), 1U) << tag << " stored twice";
    }

    ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
    const json mock_state = json::parse(rig.mock("state"));
    EXPECT_EQ(mock_state["heater"], false)
        << "heater coil at the device after restart: " << mock_state.dump();
    EXPECT_EQ(mock_state["heater_relay"], false) << mock_state.dump();
    // The restarted daemon takes what waited in incoming/ on start.
    const auto drained_by = std::chrono::steady_clock::now() + 20s;
    auto incoming_files = [&] {
      int n = 0;
      for (const auto& e : fs::directory_iterator(spool / "incoming")) {
        n += e.path().filename().string().starts_with(".") ? 0 : 1;
      }
      return n;
    };
    while (incoming_files() > 0 && std::chrono::steady_clock::now() < drained_by) {
      std::this_thread::sleep_for(20ms);
    }
    ASSERT_EQ(incoming_files(), 0) << "spool files left in incoming/ after restart";

    RpcClient client(rig.socket());
    std::map<std::string, std::vector<json>> after_by_name;
    const json listed = client.call("job.list");
    for (const auto& j : listed["jobs"]) {
      after_by_name[j["job"].value("name", "")].push_back(j);
    }
    for (const auto& [tag, id] : submitters.acknowledged) {
      ASSERT_EQ(after_by_name[tag].size(), 1U) << tag << " (" << id << ") after restart";
    }
    for (const auto& tag : submitters.spooled) {
      EXPECT_EQ(after_by_name[tag].size(), 1U)
          << "spool file " << tag << ".json became " << after_by_name[tag].size() << " jobs";
      EXPECT_TRUE(fs::exists(spool / "accepted" / (tag + ".json"))) << tag;
    }
    for (const auto& [name, jobs] : after_by_name) {
      for (const auto& j : jobs) {
        EXPECT_NE(j["state"], "forming") << j["id"] << " forming after a restart";
        if (forming.count(j["id"].get<std::string>()) != 0) {
          EXPECT_EQ(j["state"], "interrupted") << j.dump();
        }
      }
    }
    // Leftovers would queue ahead of the next cycle's job: cancel whatever still waits to plan.
    for (const auto& [name, jobs] : after_by_name) {
      for (const auto& j : jobs) {
        if (j["state"] == "submitted" || j["state"] == "planning") {
          try {
            client.call("job.cancel", json{{"id", j["id"]}});
          } catch (const thermoform::protocol::RpcError&) {
            // it finished planning meanwhile
          }
        }
      }
    }
    if (HasFatalFailure()) {
      break;
    }
  }
  std::cout << "kills: " << kills_by_phase["submission"] << " submitting, " << kills_by_phase["planning"]
            << " planning, " << kills_by_phase["forming"] << " forming (" << killed_while_forming
            << " with a job in the forming state)\n";
  if (cycles >= 3) {
    EXPECT_GT(killed_while_forming, 0) << "no kill found a job forming: the forming phase tests nothing";
  }
}
