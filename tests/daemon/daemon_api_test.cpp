// The daemon behind its socket, in-process: every bad message kind, many clients, a client that
// stops reading, and the job lifecycle through the API.
#include <algorithm>
#include <optional>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/daemon_fixture.hpp"

using namespace thermoform::daemon_core;
using namespace thermoform::daemon_core::testing;
using thermoform::protocol::ErrorCode;
using thermoform::protocol::Json;
using thermoform::protocol::RpcError;
using namespace std::chrono_literals;

namespace {

std::string test_name()
{
  return ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

Json reply(RpcClient& c, std::string_view raw)
{
  c.send_raw(raw);
  auto line = c.read_line(2s);
  EXPECT_TRUE(line) << "no reply to " << raw.substr(0, 80);
  return line ? Json::parse(*line) : Json();
}

int call_error(RpcClient& c, std::string_view method, const Json& params, std::string* message = nullptr)
{
  try {
    (void)c.call(method, params);
  } catch (const RpcError& e) {
    if (message) {
      *message = e.what();
    }
    return static_cast<int>(e.code());
  }
  return 0;
}

}  // namespace

TEST(DaemonApi, EveryBadMessageGetsAnErrorAndTheConnectionStaysUsable)
{
  DaemonFixture f(test_name());
  f.start();
  auto c = f.client();
  EXPECT_EQ(reply(*c, "{nope\n")["error"]["code"], -32700);
  EXPECT_EQ(reply(*c, "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"\xC3(\"}\n")["error"]["code"], -32700);
  EXPECT_EQ(reply(*c, "[1,2]\n")["error"]["code"], -32600);
  auto r = reply(*c, R"({"jsonrpc":"2.0","id":"x","method":7})"
                     "\n");
  EXPECT_EQ(r["error"]["code"], -32600);
  EXPECT_EQ(r["id"], "x");
  EXPECT_EQ(reply(*c, R"({"jsonrpc":"2.0","id":2,"method":"no.such"})"
                      "\n")["error"]["code"],
            -32601);
  r = reply(*c, R"({"jsonrpc":"2.0","id":3,"method":"job.get","params":{"id":5}})"
                "\n");
  EXPECT_EQ(r["error"]["code"], -32602);
  EXPECT_NE(r["error"]["message"].get<std::string>().find("id"), std::string::npos);
  EXPECT_EQ(r["error"]["data"]["field"], "id");
  // Over 1 MiB: one error for the whole line, then the next message is served.
  std::string big = R"({"jsonrpc":"2.0","id":4,"method":"server.info","params":{"pad":")";
  big += std::string((1 << 20) + 10, 'a') + "\"}}\n";
  r = reply(*c, big);
  EXPECT_EQ(r["error"]["code"], -32600);
  EXPECT_NE(r["error"]["message"].get<std::string>().find("longer than"), std::string::npos);
  // A notification (no id) to an unknown method gets no reply: the next reply is for id 5.
  c->send_raw(R"({"jsonrpc":"2.0","method":"no.such"})"
              "\n");
  r = reply(*c, R"({"jsonrpc":"2.0","id":5,"method":"server.info"})"
                "\n");
  EXPECT_EQ(r["id"], 5);
  EXPECT_EQ(r["result"]["name"], "thermoformd");
  EXPECT_EQ(c->call("machine.status")["faulted"], false);
}

TEST(DaemonApi, SixtyFourClientsAtOnce)
{
  DaemonFixture f(test_name());
  f.start();
  std::atomic<int> ok{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < 64; ++i) {
    threads.emplace_back([&] {
      try {
        RpcClient c(f.config.socket.path);
        for (int k = 0; k < 20; ++k) {
          if (c.call("machine.status").contains("faulted")) {
            ++ok;
          }
        }
      } catch (const std::exception& e) {
        ADD_FAILURE() << e.what();
      }
    });
  }
  for (auto& t : threads) {
    t.join();
  }
  EXPECT_EQ(ok, 64 * 20);
}

TEST(DaemonApi, AClientThatStopsReadingIsDroppedAndStallsNobody)
{
  DaemonFixture f(test_name(), 64 * 1024);
  f.start();
  RpcClient flooder(f.config.socket.path);
  auto other = f.client();
  // Shrink the flooder's receive buffer so its replies back up into the daemon's queue quickly.
  int small = 4096;
  ::setsockopt(flooder.fd(), SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
  std::string burst;
  for (int i = 0; i < 200; ++i) {
    burst += thermoform::protocol::make_request(i, "server.info", Json::object());
  }
  bool disconnected = false;
  for (int round = 0; round < 200 && !disconnected; ++round) {
    try {
      flooder.send_raw(burst);
    } catch (const ConnectionError&) {
      disconnected = true;
    }
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(other->call("machine.status", Json::object(), 2s)["faulted"], false);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 500ms) << "the other client was stalled";
    if (!disconnected) {
      disconnected = f.on_loop([&] { return f.daemon->server().client_count() == 1; });
    }
  }
  EXPECT_TRUE(disconnected) << "the daemon kept queueing for a client that never reads";
  EXPECT_EQ(other->call("server.info")["name"], "thermoformd");
}

TEST(DaemonApi, PlanningRunsAtTheConfiguredNiceValueAndOtherwiseAtTheDaemons)
{
  const int own = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
  for (const std::optional<int> nice : {std::optional<int>{}, std::optional<int>{std::min(own + 5, 19)}}) {
    DaemonFixture f(test_name());
    f.config.planning_nice = nice;
    f.start();
    auto c = f.client();
    auto job = c->call("job.submit", {{"job", f.job_object()}, {"base_dir", f.dir.string()}});
    ASSERT_TRUE(f.wait_state(*c, job["id"], "planned"));
    EXPECT_EQ(f.planner.plan_nice, nice.value_or(own));
    EXPECT_EQ(::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid())), own) << "only the planning thread";
  }
}

TEST(DaemonApi, SubmitPlanFormThroughTheSocketWithTheRecipeEnforced)
{
  DaemonFixture f(test_name());
  f.start();
  auto c = f.client();
  auto watcher = f.client();
  (void)watcher->call("events.subscribe", Json::object());
  auto job = c->call("job.submit", {{"job", f.job_object()}, {"base_dir", f.dir.string()}});
  const std::string id = job["id"];
  EXPECT_EQ(job["job"]["model"], (f.dir / "models" / "m.stl").string()) << "resolved against base_dir";
  ASSERT_TRUE(f.wait_state(*c, id, "planned"));
  auto planned = c->call("job.get", {{"id", id}});
  EXPECT_EQ(planned["material_hash"], "hash-1");
  EXPECT_TRUE(std::filesystem::exists(planned["outputs"]["pattern_pdf"].get<std::string>()));

  auto form = c->call("job.form", {{"id", id}});
  EXPECT_EQ(form["state"], "forming");
  EXPECT_EQ(call_error(*c, "job.form", {{"id", id}}), -32002) << "already forming";
  EXPECT_EQ(c->call("machine.status")["prompt"]["step"], "sheet_loaded");
  (void)c->call("operator.confirm", {{"id", id}, {"step", "sheet_loaded"}});
  EXPECT_EQ(c->call("machine.status")["heater"], true);
  // The simulated operator: raise the clip, load the container, lower the clip.
  std::this_thread::sleep_for(400ms);
  EXPECT_EQ(c->call("machine.status")["step"], "transfer");
  f.on_machine([&] { f.machine.inputs.clip_height_mm = 60.0; });
  std::this_thread::sleep_for(20ms);
  f.on_machine([&] {
    f.machine.inputs.container_present = true;
    f.machine.inputs.clip_height_mm = 0.5;
  });
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(c->call("machine.status")["step"], "await_removal");
  (void)c->call("operator.confirm", {{"id", id}, {"step", "removed"}});
  ASSERT_TRUE(f.wait_state(*c, id, "done"));

  auto audit = f.on_loop([&] { return f.daemon->store().audit_log(); });
  std::optional<std::int64_t> on_ns;
  double heat_s = 0;
  for (const auto& a : audit) {
    if (a.output == "heater" && a.on) {
      on_ns = a.clock_ns;
    } else if (a.output == "heater" && on_ns) {
      heat_s = static_cast<double>(a.clock_ns - *on_ns) / 1e9;
      on_ns.reset();
    }
  }
  EXPECT_NEAR(heat_s, 0.3, 0.02) << "heater on for heat_seconds on the daemon's clock";

  // The watcher saw the states, the heating countdown and the prompts.
  std::set<std::string> methods;
  while (auto n = watcher->next_notification(50ms)) {
    methods.insert(n->method);
  }
  EXPECT_TRUE(methods.count("job.state"));
  EXPECT_TRUE(methods.count("job.progress"));
  EXPECT_TRUE(methods.count("operator.prompt"));
  EXPECT_TRUE(methods.count("machine.state"));
}

TEST(DaemonApi, FormingRefusesAChangedMaterialProfile)
{
  DaemonFixture f(test_name());
  f.start();
  auto c = f.client();
  const std::string id = c->call("job.submit", {{"job", f.job_object()}, {"base_dir", f.dir.string()}})["id"];
  ASSERT_TRUE(f.wait_state(*c, id, "planned"));
  {
    std::lock_guard lock(f.planner.mutex);
    f.planner.hash = "hash-2";
  }
  std::string message;
  EXPECT_EQ(call_error(*c, "job.form", {{"id", id}}, &message), -32005);
  EXPECT_NE(message.find("pattern was computed for other parameters"), std::string::npos) << message;
  EXPECT_EQ(c->call("job.get", {{"id", id}})["state"], "planned");
}

TEST(DaemonApi, FormingAPlanThatWastesASheetNeedsTheWarningsAcknowledged)
{
  DaemonFixture f(test_name());
  {
    std::lock_guard lock(f.planner.mutex);
    f.planner.findings = Json::array(
        {{{"kind", "draft"}, {"severity", "warning"}, {"message", "draft: wall with 0.0 deg draft"}},
         {{"kind", "web"}, {"severity", "warning"}, {"message", "web: 2.0 mm2 of sheet gathers"}},
         {{"kind", "unreached"}, {"severity", "note"}, {"message", "unreached: 1.5 mm2"}}});
  }
  f.start();
  auto c = f.client();
  const std::string id = c->call("job.submit", {{"job", f.job_object()}, {"base_dir", f.dir.string()}})["id"];
  ASSERT_TRUE(f.wait_state(*c, id, "planned"));
  // The findings are stored with the job and listed by job.get.
  const Json job = c->call("job.get", {{"id", id}});
  ASSERT_EQ(job["findings"].size(), 3u);
  EXPECT_EQ(job["findings"][1]["kind"], "web");

  std::string message;
  EXPECT_EQ(call_error(*c, "job.form", {{"id", id}}, &message), -32010);
  EXPECT_NE(message.find("web: 2.0 mm2"), std::string::npos) << message;  // the one that wastes a sheet
  EXPECT_EQ(message.find("draft"), std::string::npos)
      << "a draft warning does not stop a forming: " << message;
  EXPECT_EQ(c->call("job.get", {{"id", id}})["state"], "planned");
  EXPECT_EQ(call_error(*c, "job.form", {{"id", id}, {"acknowledge_warnings", "yes"}}), -32602) << "a boolean";
  EXPECT_EQ(c->call("job.form", {{"id", id}, {"acknowledge_warnings", true}})["state"], "forming");
  (void)c->call("job.cancel", {{"id", id}});
}

TEST(DaemonApi, FormingAPlanWithOnlyOtherWarningsNeedsNoAcknowledgement)
{
  DaemonFixture f(test_name());
  {
    std::lock_guard lock(f.planner.mutex);
    f.planner.findings =
        Json::array({{{"kind", "draft"}, {"severity", "warning"}, {"message", "draft"}},
                     {{"kind", "thin_sheet"}, {"severity", "note"}, {"message", "a note only"}}});
  }
  f.start();
  auto c = f.client();
  const std::string id = c->call("job.submit", {{"job", f.job_object()}, {"base_dir", f.dir.string()}})["id"];
  ASSERT_TRUE(f.wait_state(*c, id, "planned"));
  EXPECT_EQ(c->call("job.form", {{"id", id}})["state"], "forming");
  (void)c->call("job.cancel", {{"id", id}});
}

TEST(DaemonApi, SubmitRejectsBadJobsNamingTheField)
{
  DaemonFixture f(test_name());
  f.start();
  auto c = f.client();
  std::string message;
  auto job = f.job_object();
  job["model"] = "../../../etc/passwd";
  EXPECT_EQ(call_error(*c, "job.submit", {{"job", job}, {"base_dir", f.dir.string()}}, &message), -32007);
  EXPECT_NE(message.find("outside the allowed roots"), std::string::npos) << message;
  job = f.job_object();
  job["material"] = "unobtainium";
  EXPECT_EQ(call_error(*c, "job.submit", {{"job", job}, {"base_dir", f.dir.string()}}, &message), -32007);
  EXPECT_NE(message.find("job.material"), std::string::npos) << message;
  job = f.job_object();
  job["model"] = "models/none.stl";
  EXPECT_EQ(call_error(*c, "job.submit", {{"job", job}, {"base_dir", f.dir.string()}}, &message), -32007);
  EXPECT_NE(message.find("no such file"), std::string::npos) << message;
  EXPECT_EQ(call_error(*c, "job.submit", {{"job", 3}}), -32007);
  EXPECT_EQ(call_error(*c, "job.submit", Json::object()), -32602);
  EXPECT_EQ(call_error(*c, "job.get", {{"id", "j404"}}), -32001);
  EXPECT_EQ(c->call("job.list")["jobs"].size(), 0U);
}

TEST(DaemonApi, ProfilesListShowsWhatAJobMayNameWithItsRecipeAndSizes)
{
  DaemonFixture f(test_name());
  f.start();
  auto c = f.client();
  {
    std::lock_guard lock(f.planner.mutex);
    f.planner.recipe = HeatRecipe{42.0, 12.0, 7.0};
    f.planner.hash = "hash-now";
  }
  const auto list = c->call("profiles.list");
  ASSERT_EQ(list["materials"].size(), 1U) << list.dump();
  const auto& pvc = list["materials"][0];
  EXPECT_EQ(pvc["name"], "pvc");
  EXPECT_EQ(pvc["heat_seconds"], 42.0) << "the recipe as the planner reads it now";
  EXPECT_EQ(pvc["transfer_limit_seconds"], 12.0);
  EXPECT_EQ(pvc["vacuum_hold_seconds"], 7.0);
  EXPECT_EQ(pvc["thickness_mm"], 0.5);
  EXPECT_EQ(pvc["content_hash"], "hash-now");
  ASSERT_EQ(list["machines"].size(), 1U);
  EXPECT_EQ(list["machines"][0]["name"], "bench-former");
  EXPECT_EQ(list["machines"][0]["working_area_x_mm"], 110.0);
  EXPECT_EQ(list["machines"][0]["working_area_y_mm"], 100.0);
  EXPECT_EQ(list["machines"][0]["max_draw_depth_mm"], 50.0);
  ASSERT_EQ(list["problems"].size(), 1U);
  EXPECT_EQ(list["problems"][0]["file"], "materials/broken.json");
  EXPECT_EQ(call_error(*c, "profiles.list", {{"kind", "material"}}), -32602) << "it takes no params";
}

TEST(DaemonApi, MachineStatusCarriesTheSheetTemperatureOnlyWhenTheDeviceHasOne)
{
  DaemonFixture f(test_name());
  f.start();
  auto c = f.client();
  EXPECT_FALSE(c->call("machine.status")["inputs"].contains("sheet_temperature_c"))
      << "no input, no key (never a made-up value)";
  f.on_machine([&] { f.machine.inputs.sheet_temperature_c = 87.5; });
  Json status;
  for (int i = 0; i < 100; ++i) {
    status = c->call("machine.status");
    if (status["inputs"].contains("sheet_temperature_c")) {
      break;
    }
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(status["inputs"]["sheet_temperature_c"], 87.5) << status.dump();
}

TEST(DaemonApi, CancelWhilePlanningAndEstopWhileHeating)
{
  DaemonFixture f(test_name());
  f.planner.block = true;
  f.start();
  auto c = f.client();
  const std::string a = c->call("job.submit", {{"job", f.job_object()}, {"base_dir", f.dir.string()}})["id"];
  ASSERT_TRUE(f.wait_state(*c, a, "planning"));
  (void)c->call("job.cancel", {{"id", a}});
  EXPECT_EQ(c->call("job.get", {{"id", a}})["state"], "cancelled");
  f.planner.block = false;

  const std::string b = c->call("job.submit", {{"job", f.job_object()}, {"base_dir", f.dir.string()}})["id"];
  ASSERT_TRUE(f.wait_state(*c, b, "planned"));
  EXPECT_EQ(c->call("job.get", {{"id", a}})["state"], "cancelled") << "a late plan result does not revive it";
  {
    std::lock_guard lock(f.planner.mutex);
    f.planner.recipe.heat_seconds = 60.0;
  }
  (void)c->call("job.form", {{"id", b}});
  (void)c->call("operator.confirm", {{"id", b}, {"step", "sheet_loaded"}});
  EXPECT_TRUE(f.on_machine([&] { return f.machine.heater; }));
  auto status = c->call("machine.estop");
  EXPECT_EQ(status["faulted"], true);
  EXPECT_FALSE(f.on_machine([&] { return f.machine.heater; }));
  auto job = c->call("job.get", {{"id", b}});
  EXPECT_EQ(job["state"], "failed");
  EXPECT_NE(job["reason"].get<std::string>().find("e-stop"), std::string::npos);
  EXPECT_EQ(call_error(*c, "job.form", {{"id", b}}), -32002);
  f.on_machine([&] { f.machine.inputs.estop_pressed = true; });
  EXPECT_EQ(call_error(*c, "machine.reset", Json::object()), -32006);
  f.on_machine([&] { f.machine.inputs.estop_pressed = false; });
  EXPECT_EQ(c->call("machine.reset")["faulted"], false);
}

TEST(DaemonApi, RestartReportsAFormingJobInterruptedAndKeepsTheRest)
{
  DaemonFixture f(test_name());
  {
    std::filesystem::create_directories(f.config.state_dir);
    JobStore store(f.config.state_dir / "jobs.db");
    thermoform::protocol::JobSpec spec;
    spec.model = (f.dir / "models" / "m.stl").string();
    spec.material = "pvc";
    spec.machine = "test";
    (void)store.create(spec);
    (void)store.create(spec);
    store.set_state("j1", JobState::forming);
    store.set_plan("j2", "hash-1", "/x", Json::object());
    store.set_state("j2", JobState::planned);
  }
  f.start();
  auto c = f.client();
  auto j1 = c->call("job.get", {{"id", "j1"}});
  EXPECT_EQ(j1["state"], "interrupted");
  EXPECT_EQ(c->call("job.get", {{"id", "j2"}})["state"], "planned");
  EXPECT_FALSE(f.on_machine([&] { return f.machine.heater || f.machine.pump; }));
  EXPECT_GE(f.machine.all_off_calls, 1) << "outputs driven safe at start-up";
}
