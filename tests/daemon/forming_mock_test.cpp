// The sequencer over the drivers' in-process mock machine (register-level driver, simulated
// former and operator) on a virtual clock: the same code path thermoformd runs on the mock backend.
#include <gtest/gtest.h>

#include "thermoform/daemon_core/drivers_port.hpp"
#include "thermoform/daemon_core/forming.hpp"

using namespace thermoform::daemon_core;
namespace base = thermoform::base;
namespace drv = thermoform::drivers;
using namespace std::chrono_literals;

namespace {

struct MockRun {
  base::VirtualClock clock;
  std::unique_ptr<DriversMachinePort> port;
  std::vector<std::pair<std::string, bool>> outputs;
  std::vector<base::TimePoint> heater_times;
  std::optional<FormingEnd> end;
  std::string reason;
  std::unique_ptr<FormingController> controller;

  explicit MockRun(drv::OperatorBehaviour behaviour = automatic())
  {
    port = std::make_unique<DriversMachinePort>(drv::open_default_mock_machine(clock, {}, behaviour));
    FormingEvents e;
    e.output_changed = [this](const std::string& o, bool on, base::TimePoint at) {
      outputs.emplace_back(o, on);
      if (o == "heater") {
        heater_times.push_back(at);
      }
    };
    e.finished = [this](const std::string&, FormingEnd how, const std::string& why) {
      end = how;
      reason = why;
    };
    controller = std::make_unique<FormingController>(*port, clock, port->clip_limits(1.0), e, 600.0);
    controller->drive_safe();
    heater_times.clear();
    outputs.clear();
  }

  static drv::OperatorBehaviour automatic()
  {
    drv::OperatorBehaviour b;
    b.mode = drv::OperatorBehaviour::Mode::automatic;
    return b;
  }

  /// Scans at 50 Hz, waking early for the sequencer's deadlines, as the daemon's loop does.
  void run_for(base::Duration span)
  {
    const auto until = clock.now() + span;
    while (clock.now() < until) {
      auto next = clock.now() + 20ms;
      if (auto deadline = controller->next_deadline(); deadline && *deadline<next&& * deadline> clock.now()) {
        next = *deadline;
      }
      clock.advance(std::min(next, until) - clock.now());
      controller->tick();
    }
  }
};

}  // namespace

TEST(FormingOnMock, FullRecipeWithTheSimulatedOperator)
{
  MockRun run;
  run.run_for(100ms);
  ASSERT_FALSE(run.controller->faulted()) << run.controller->fault_reason();
  ASSERT_EQ(run.controller->start("j1", HeatRecipe{300.0, 20.0, 30.0}), std::nullopt);
  ASSERT_EQ(run.controller->confirm("j1", "sheet_loaded"), std::nullopt);
  run.run_for(300s);
  ASSERT_EQ(run.controller->step(), FormingStep::transfer);
  run.run_for(20s);  // the operator raises, loads and lowers in a few seconds
  ASSERT_EQ(run.controller->step(), FormingStep::vacuum) << run.reason;
  run.run_for(31s);
  ASSERT_EQ(run.controller->step(), FormingStep::await_removal) << run.reason;
  ASSERT_EQ(run.controller->confirm("j1", "removed"), std::nullopt);
  ASSERT_TRUE(run.end);
  EXPECT_EQ(*run.end, FormingEnd::done) << run.reason;
  ASSERT_EQ(run.heater_times.size(), 2U);
  EXPECT_EQ(run.heater_times[1] - run.heater_times[0], std::chrono::duration_cast<base::Duration>(300s));
  auto& former = run.port->mock()->former();
  EXPECT_FALSE(former.state().heater_relay);
  EXPECT_FALSE(former.state().pump_relay);
}

TEST(FormingOnMock, EstopAtTheDeviceDropsTheHeaterWithinAScan)
{
  MockRun run;
  run.run_for(100ms);
  ASSERT_EQ(run.controller->start("j1", HeatRecipe{300.0, 20.0, 30.0}), std::nullopt);
  ASSERT_EQ(run.controller->confirm("j1", "sheet_loaded"), std::nullopt);
  run.run_for(10s);
  run.port->mock()->former().set_estop(true);
  run.run_for(20ms);
  ASSERT_TRUE(run.end);
  EXPECT_EQ(run.reason, "e-stop pressed");
  EXPECT_TRUE(run.controller->faulted());
  EXPECT_FALSE(run.port->mock()->former().state().heater_relay);
  EXPECT_TRUE(run.controller->reset()) << "refused while pressed";
  run.port->mock()->former().set_estop(false);
  run.run_for(40ms);
  EXPECT_EQ(run.controller->reset(), std::nullopt);
}

TEST(FormingOnMock, OperatorTooSlowBreaksTheTransferLimit)
{
  auto slow = MockRun::automatic();
  slow.slowness = 10.0;
  MockRun run(slow);
  run.run_for(100ms);
  ASSERT_EQ(run.controller->start("j1", HeatRecipe{5.0, 20.0, 30.0}), std::nullopt);
  ASSERT_EQ(run.controller->confirm("j1", "sheet_loaded"), std::nullopt);
  run.run_for(60s);
  ASSERT_TRUE(run.end);
  EXPECT_NE(run.reason.find("transfer took longer"), std::string::npos) << run.reason;
  EXPECT_FALSE(run.port->mock()->former().state().pump_relay);
}

TEST(FormingOnMock, OperatorDisturbingTheClipWhileHeatingFaults)
{
  auto disturb = MockRun::automatic();
  disturb.disturb_after_seconds = 60.0;
  MockRun run(disturb);
  run.run_for(100ms);
  ASSERT_EQ(run.controller->start("j1", HeatRecipe{300.0, 20.0, 30.0}), std::nullopt);
  ASSERT_EQ(run.controller->confirm("j1", "sheet_loaded"), std::nullopt);
  run.run_for(100s);
  ASSERT_TRUE(run.end);
  EXPECT_NE(run.reason.find("clip moved while heating"), std::string::npos) << run.reason;
  EXPECT_FALSE(run.port->mock()->former().state().heater_relay);
}

TEST(FormingOnMock, LostLinkFaultsAndTheDeviceWatchdogIsTheBackstop)
{
  MockRun run;
  run.run_for(100ms);
  ASSERT_EQ(run.controller->start("j1", HeatRecipe{300.0, 20.0, 30.0}), std::nullopt);
  ASSERT_EQ(run.controller->confirm("j1", "sheet_loaded"), std::nullopt);
  run.run_for(5s);
  run.port->mock()->drop_link();
  run.run_for(20ms);
  ASSERT_TRUE(run.end);
  EXPECT_NE(run.reason.find("device lost"), std::string::npos) << run.reason;
  // The host could not reach the device to switch off: the device's watchdog does it.
  run.run_for(2s);
  EXPECT_FALSE(run.port->mock()->former().state().heater_relay);
}
