// thermoformctl -> socket -> thermoformd -> Modbus TCP -> thermoform-mockdev, all real processes.
#include <gtest/gtest.h>

#include "support/machine_rig.hpp"

using namespace thermoform::daemon_core::testing;
using nlohmann::json;
using namespace std::chrono_literals;

namespace {

std::string test_name()
{
  return ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

/// Submits the job, plans it, starts forming and confirms the sheet; returns the job id.
std::string plan_and_heat(MachineRig& rig)
{
  auto [code, id] = rig.ctl("submit " + (rig.dir / "job.json").string());
  EXPECT_EQ(code, 0) << id;
  id.erase(id.find_last_not_of('\n') + 1);
  auto [wcode, wout] = rig.watch_until(id, "planned");
  EXPECT_EQ(wcode, 0) << wout;
  auto [fcode, fout] = rig.ctl("form " + id);
  EXPECT_EQ(fcode, 0) << fout;
  auto [ccode, cout] = rig.ctl("confirm " + id + " sheet_loaded");
  EXPECT_EQ(ccode, 0) << cout;
  return id;
}

}  // namespace

TEST(EndToEnd, HeaterCoilOnForHeatSecondsAndPumpAfterClipDown)
{
  MachineRig rig(test_name(), 2.0, 1.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoform-mockdev, thermoformd or thermoformctl not built";
  }
  ASSERT_TRUE(rig.start_mockdev()) << slurp(rig.dir / "mockdev.log");
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
  const auto id = plan_and_heat(rig);
  ASSERT_TRUE(rig.wait_step("await_removal", 60s)) << slurp(rig.dir / "thermoformd.log");
  auto [code, out] = rig.ctl("confirm " + id + " removed");
  EXPECT_EQ(code, 0) << out;
  EXPECT_EQ(rig.ctl_json("show " + id)["state"], "done");

  // The record logs a clip movement when it ends; the clip crossed down_max_mm (where the daemon
  // counts it as down) clip_down_max_mm / speed before the end of the lowering movement.
  std::optional<double> heater_on, heater_off, pump_on, clip_down_after_raise, container_in;
  bool raised = false;
  for (const auto& e : rig.events()) {
    const std::string kind = e["kind"], name = e["name"];
    const double t = e["t_ms"], v = e["value"];
    if (kind == "output" && name == "heater") {
      (v != 0 ? heater_on : heater_off) = t;
    }
    if (kind == "input" && name == "container_present" && v != 0 && !container_in) {
      container_in = t;
    }
    if (kind == "input" && name == "clip_height_mm" && heater_off) {
      raised = raised || v >= 60.0;
      if (raised && v <= MachineRig::clip_down_max_mm && container_in && !clip_down_after_raise) {
        clip_down_after_raise = t - 1000.0 * MachineRig::clip_down_max_mm / MachineRig::clip_speed_mm_per_s;
      }
    }
    if (kind == "output" && name == "pump" && v != 0 && !pump_on) {
      pump_on = t;
    }
  }
  ASSERT_TRUE(heater_on && heater_off && pump_on && clip_down_after_raise) << slurp(rig.record);
  EXPECT_NEAR(*heater_off - *heater_on, 2000.0, 50.0) << "heater coil on-time at the device, ms";
  EXPECT_GT(*pump_on, *container_in) << "pump only with the container in";
  EXPECT_GE(*pump_on, *clip_down_after_raise - 1.0) << "pump only once the clip is down on the container";
  EXPECT_LT(*pump_on - *clip_down_after_raise, 100.0) << "pump within a scan or so of the clip landing";
}

TEST(EndToEnd, KillNineWhileHeatingTheDeviceWatchdogDropsTheHeaterAndTheJobComesBackInterrupted)
{
  MachineRig rig(test_name(), 30.0, 1.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoform-mockdev, thermoformd or thermoformctl not built";
  }
  ASSERT_TRUE(rig.start_mockdev());
  ASSERT_TRUE(rig.start_daemon());
  const auto id = plan_and_heat(rig);
  ASSERT_TRUE(rig.wait_step("heating", 10s));
  std::this_thread::sleep_for(500ms);
  const double killed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
  rig.daemon->stop(SIGKILL);
  std::this_thread::sleep_for(1500ms);
  std::optional<double> heater_off;
  for (const auto& e : rig.events()) {
    if (e["kind"] == "output" && e["name"] == "heater" && e["value"] == 0 &&
        e["t_ms"].get<double>() > killed_ms) {
      heater_off = e["t_ms"].get<double>();
    }
  }
  ASSERT_TRUE(heater_off) << "the heater stayed on after the daemon died:\n" << slurp(rig.record);
  EXPECT_LT(*heater_off - killed_ms, 1000.0 + 150.0) << "within the 1 s device watchdog (+ a poll period)";

  std::filesystem::remove(
      rig.socket());  // kill -9 leaves the socket file behind; the daemon replaces it anyway
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
  auto job = rig.ctl_json("show " + id);
  EXPECT_EQ(job["state"], "interrupted") << job.dump();
  auto status = rig.ctl_json("status");
  EXPECT_EQ(status["heater"], false);
  EXPECT_EQ(status["inputs"]["heater_on"], false);
  EXPECT_EQ(rig.ctl_json("jobs")["jobs"].size(), 1U) << "nothing else in the store is lost";
  // The device latched its watchdog cut: the machine reports it until the operator resets.
  EXPECT_EQ(status["faulted"], true);
  EXPECT_NE(status["fault_reason"].get<std::string>().find("watchdog"), std::string::npos) << status.dump();
  auto [code, out] = rig.ctl("reset");
  EXPECT_EQ(code, 0) << out;
}
