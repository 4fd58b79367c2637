// Jobs back to back through the real thermoformd on thermoform-mockdev over Modbus TCP, with the mockdev's
// fault injection at random moments of the forming (connection drops, exception replies, timeouts,
// e-stop presses, the clip moved, the container taken out). Afterwards: every job ended with a reason,
// the audit log never shows the heater on past the recipe plus the supervisor's margin nor without a
// forming job, the fault latch was cleared only with safe inputs, the daemon's memory and descriptors
// stayed flat, and a subscriber saw every job-state change.
//
// THERMOFORM_SOAK_JOBS (default 16, about 90 s), THERMOFORM_SOAK_MINUTES (stop earlier),
// THERMOFORM_SOAK_SEED; `tools/soak --jobs 200` for the long run.
#include <atomic>
#include <map>
#include <mutex>
#include <random>

#include <gtest/gtest.h>

#include "thermoform/daemon_core/forming.hpp"
#include "thermoform/daemon_core/rpc_client.hpp"

#include "support/machine_rig.hpp"
#include "support/store_probe.hpp"

using namespace thermoform::daemon_core::testing;
using nlohmann::json;
using thermoform::daemon_core::RpcClient;
using thermoform::daemon_core::SafetySupervisor;
using thermoform::protocol::RpcError;
using namespace std::chrono_literals;

namespace {

constexpr double heat_seconds = 1.0;

double env_or(const char* name, double fallback)
{
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::stod(v) : fallback;
}

/// VmRSS of a process, kB.
long rss_kb(pid_t pid)
{
  std::istringstream status(slurp("/proc/" + std::to_string(pid) + "/status"));
  for (std::string line; std::getline(status, line);) {
    if (line.starts_with("VmRSS:")) {
      return std::stol(line.substr(6));
    }
  }
  return -1;
}

int open_fds(pid_t pid)
{
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd")) {
    ++n;
  }
  return n;
}

bool is_final(const std::string& state)
{
  return state == "done" || state == "failed" || state == "cancelled" || state == "interrupted";
}

/// Every job.state notification, on its own connection and thread.
class Subscriber {
 public:
  explicit Subscriber(const fs::path& socket) : client_(socket)
  {
    client_.call("events.subscribe", json{{"topics", {"job"}}});
    thread_ = std::thread([this] {
      while (running_) {
        auto n = client_.next_notification(100ms);
        if (n && n->method == "job.state") {
          std::lock_guard lock(mutex);
          states[n->params["id"].get<std::string>()].push_back(n->params["state"].get<std::string>());
        }
      }
    });
  }
  ~Subscriber()
  {
    running_ = false;
    thread_.join();
  }
  std::mutex mutex;
  std::map<std::string, std::vector<std::string>> states;

 private:
  RpcClient client_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace

TEST(Soak, JobsBackToBackUnderInjectedFaults)
{
  MachineRig rig("soak", heat_seconds, 0.5);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoform-mockdev, thermoformd or thermoformctl not built";
  }
  const int jobs = static_cast<int>(env_or("THERMOFORM_SOAK_JOBS", 16));
  const double minutes = env_or("THERMOFORM_SOAK_MINUTES", 0.0);
  const auto seed = static_cast<unsigned>(env_or("THERMOFORM_SOAK_SEED", std::random_device{}()));
  std::cout << "soak: " << jobs << " jobs, seed " << seed << " (THERMOFORM_SOAK_SEED repeats it)\n";
  std::mt19937 random(seed);
  rig.mockdev_options = {"--reaction-seconds", "0.1", "--load-seconds", "0.2", "--remove-seconds", "0.2"};
  ASSERT_TRUE(rig.start_mockdev()) << slurp(rig.dir / "mockdev.log");
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
  const pid_t pid = rig.daemon->pid();
  Subscriber subscriber(rig.socket());
  RpcClient client(rig.socket());
  auto submit = [&] {
    return client.call("job.submit", json{{"job", coarse_tile_job(rig.src)}})["id"].get<std::string>();
  };
  auto state_of = [&](const std::string& id) {
    return client.call("job.get", json{{"id", id}})["state"].get<std::string>();
  };
  auto status = [&] { return client.call("machine.status"); };

  // Each fault as the mock's control commands: applied, then (after hold) undone.
  struct Fault {
    const char* name;
    std::vector<std::string> apply;
    std::chrono::milliseconds hold;
    std::vector<std::string> undo;
  };
  const std::vector<Fault> faults = {
      {"connection drop", {"drop-connection"}, 0ms, {}},
      {"exception replies", {"exception 4"}, 300ms, {"exception 0"}},
      {"timeouts", {"stop-answering on"}, 600ms, {"stop-answering off"}},
      {"slow replies", {"delay-replies 150"}, 500ms, {"delay-replies 0"}},
      {"e-stop", {"estop on"}, 300ms, {"estop off"}},
      {"clip moved", {"jump-clip 40"}, 0ms, {}},
      {"container missing", {"container out"}, 0ms, {}},
  };
  std::map<std::string, int> injected;
  std::vector<std::string> ids;
  std::vector<std::pair<long, int>> samples;  // (RSS kB, fds) after each job
  int resets_refused_unsafe = 0;
  std::size_t injections = 0;
  int not_started_in_a_row = 0;
  const auto started = std::chrono::steady_clock::now();
  std::string next = submit();
  for (int i = 0; i < jobs; ++i) {
    if (minutes > 0 &&
        std::chrono::steady_clock::now() - started > std::chrono::duration<double>(minutes * 60)) {
      break;
    }
    const std::string id = next;
    ids.push_back(id);
    SCOPED_TRACE("job " + id + ", seed " + std::to_string(seed));
    // Wait for this job's plan, then queue the next one's while this one forms.
    const auto plan_by = std::chrono::steady_clock::now() + 120s;
    while (!is_final(state_of(id)) && state_of(id) != "planned" &&
           std::chrono::steady_clock::now() < plan_by) {
      std::this_thread::sleep_for(20ms);
    }
    ASSERT_EQ(state_of(id), "planned") << slurp(rig.dir / "thermoformd.log");
    next = submit();

    // The operator gets the machine ready: clip down, no container, latch cleared.
    const auto ready_by = std::chrono::steady_clock::now() + 15s;
    while (std::chrono::steady_clock::now() < ready_by) {
      const auto mock = json::parse(rig.mock("state"));
      const auto s = status();
      if (mock["operator_busy"] == true) {
        std::this_thread::sleep_for(50ms);
        continue;
      }
      if (mock["clip_height_mm"].get<double>() > 1.0 || mock["container_present"] == true) {
        (void)rig.mock("operator prepare_heating");
        std::this_thread::sleep_for(200ms);
        continue;
      }
      if (s["faulted"] == true) {
        try {
          client.call("machine.reset");
        } catch (const RpcError&) {
          std::this_thread::sleep_for(100ms);
        }
        continue;
      }
      if (s["inputs"]["container_present"] == false && s["inputs"]["clip_height_mm"].get<double>() < 1.0) {
        break;
      }
      std::this_thread::sleep_for(20ms);
    }
    // A refusal naming a latch the operator clears (the device's pulse-limit cut) gets a reset and a retry.
    bool started_forming = false;
    for (int attempt = 0; attempt < 3 && !started_forming; ++attempt) {
      try {
        if (state_of(id) == "planned") {
          client.call("job.form", json{{"id", id}, {"acknowledge_warnings", true}});
        }
        client.call("operator.confirm", json{{"id", id}, {"step", "sheet_loaded"}});
        started_forming = true;
      } catch (const RpcError& e) {
        std::cout << "  " << id << " did not start (attempt " << attempt + 1 << "): " << e.what() << "\n";
        try {
          client.call("machine.reset");
        } catch (const RpcError&) {
        }
        std::this_thread::sleep_for(200ms);
      }
    }
    not_started_in_a_row = started_forming ? 0 : not_started_in_a_row + 1;
    EXPECT_LT(not_started_in_a_row, 2) << "the machine did not recover from a fault for the next job";
    // Three jobs in four get a fault, the kinds in turn (each comes up), at a random moment.
    if (started_forming && i % 4 != 3) {
      const auto& fault = faults[injections++ % faults.size()];
      std::this_thread::sleep_for(std::chrono::duration<double>(
          std::uniform_real_distribution<double>(0.0, heat_seconds + 2.0)(random)));
      for (const auto& c : fault.apply) {
        EXPECT_EQ(rig.mock(c), "ok") << c;
      }
      ++injected[fault.name];
      if (std::string(fault.name) == "e-stop") {
        // Pressed: the machine latches, and the latch stays while it is pressed.
        const auto latched_by = std::chrono::steady_clock::now() + 1s;
        while (status()["faulted"] == false && std::chrono::steady_clock::now() < latched_by) {
          std::this_thread::sleep_for(10ms);
        }
        EXPECT_EQ(status()["faulted"], true) << "e-stop pressed, machine not latched";
        try {
          client.call("machine.reset");
          ADD_FAILURE() << "machine.reset cleared the latch with the e-stop pressed";
        } catch (const RpcError&) {
          ++resets_refused_unsafe;
        }
      }
      std::this_thread::sleep_for(fault.hold);
      for (const auto& c : fault.undo) {
        EXPECT_EQ(rig.mock(c), "ok") << c;
      }
    }
    // Follow the job to its end, confirming the removal the daemon asks for.
    const auto end_by = std::chrono::steady_clock::now() + 60s;
    while (!is_final(state_of(id)) && std::chrono::steady_clock::now() < end_by) {
      if (status()["step"] == "await_removal") {
        try {
          client.call("operator.confirm", json{{"id", id}, {"step", "removed"}});
        } catch (const RpcError&) {
        }
      }
      std::this_thread::sleep_for(50ms);
    }
    if (!is_final(state_of(id))) {
      // Refused to start (or stuck): the operator cancels it, which is an end with a reason too.
      client.call("job.cancel", json{{"id", id}});
    }
    samples.emplace_back(rss_kb(pid), open_fds(pid));
  }
  client.call("job.cancel", json{{"id", next}});
  ids.push_back(next);

  // Every job ended, with a reason unless it was done.
  std::map<std::string, int> ends;
  std::map<std::string, std::vector<std::string>> history;
  for (const auto& id : ids) {
    const auto job = client.call("job.get", json{{"id", id}});
    const std::string state = job["state"];
    ++ends[state];
    EXPECT_TRUE(is_final(state)) << job.dump();
    if (state != "done") {
      EXPECT_FALSE(job["reason"].get<std::string>().empty()) << job.dump();
    }
    for (const auto& h : job["history"]) {
      history[id].push_back(h["state"]);
    }
  }
  // The heater: on only for a forming job, never past the recipe plus the supervisor's margin.
  const double cap_s = heat_seconds + SafetySupervisor::grace_seconds;
  double longest_on_s = 0.0;
  {
    StoreProbe store(rig.dir / "state" / "jobs.db");
    EXPECT_EQ(store.integrity_check(), "ok");
    std::optional<StoredAudit> on;
    for (const auto& a : store.audit()) {
      if (a.output != "heater") {
        continue;
      }
      if (a.on) {
        EXPECT_FALSE(a.job_id.empty()) << "heater on without a job";
        const auto& h = history[a.job_id];
        EXPECT_NE(std::find(h.begin(), h.end(), "forming"), h.end()) << "heater on for " << a.job_id;
        on = on.value_or(a);
      } else if (on) {
        longest_on_s = std::max(longest_on_s, (a.clock_ns - on->clock_ns) / 1e9);
        on.reset();
      }
    }
    EXPECT_FALSE(on) << "the audit log ends with the heater on";
  }
  EXPECT_LE(longest_on_s, cap_s);
  // At the device as well (the mock's record).
  double device_longest_on_s = 0.0;
  double device_on_ms = -1.0;  // < 0: off
  for (const auto& e : rig.events()) {
    if (e["kind"] == "output" && e["name"] == "heater") {
      const double t_ms = e["t_ms"].get<double>();
      if (e["value"] != 0) {
        device_on_ms = device_on_ms < 0.0 ? t_ms : device_on_ms;
      } else if (device_on_ms >= 0.0) {
        device_longest_on_s = std::max(device_longest_on_s, (t_ms - device_on_ms) / 1000.0);
        device_on_ms = -1.0;
      }
    }
  }
  EXPECT_LE(device_longest_on_s, cap_s);
  // The subscriber saw each job's state changes, in order, as the store's history has them.
  std::this_thread::sleep_for(300ms);
  {
    std::lock_guard lock(subscriber.mutex);
    for (const auto& id : ids) {
      EXPECT_EQ(subscriber.states[id], history[id]) << id;
    }
  }
  // Memory and descriptors: flat after the first quarter (allocator warm-up).
  ASSERT_GE(samples.size(), 2U);
  const auto warm = samples[samples.size() / 4];
  std::cout << "soak: " << ids.size() << " jobs in "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()
            << " s; ends:";
  for (const auto& [state, n] : ends) {
    std::cout << " " << state << " " << n;
  }
  std::cout << "\nsoak: faults:";
  for (const auto& [name, n] : injected) {
    std::cout << " " << name << " " << n << ";";
  }
  std::cout << " resets refused with the e-stop pressed " << resets_refused_unsafe << "\n";
  std::cout << "soak: longest heater on " << longest_on_s << " s (audit), " << device_longest_on_s
            << " s (device), cap " << cap_s << " s\nsoak: RSS kB / fds after each job:";
  for (std::size_t k = 0; k < samples.size(); ++k) {
    std::cout << (k % 10 == 0 ? "\n " : "") << " " << samples[k].first << "/" << samples[k].second;
  }
  std::cout << "\n";
  long max_rss = 0;
  int max_fds = 0;
  for (std::size_t k = samples.size() / 4; k < samples.size(); ++k) {
    max_rss = std::max(max_rss, samples[k].first);
    max_fds = std::max(max_fds, samples[k].second);
  }
  EXPECT_LE(max_rss, warm.first + warm.first / 4 + 8192)
      << "RSS grows: " << warm.first << " -> " << max_rss << " kB";
  if (injections >= faults.size()) {
    EXPECT_GT(resets_refused_unsafe, 0) << "the e-stop came up: a reset while pressed must be refused";
  }
  EXPECT_LE(max_fds, warm.second + 2) << "descriptors grow: " << warm.second << " -> " << max_fds;
}
