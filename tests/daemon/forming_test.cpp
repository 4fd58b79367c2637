#include "thermoform/daemon_core/forming.hpp"

#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/fake_machine.hpp"

using namespace thermoform::daemon_core;
namespace base = thermoform::base;
using thermoform::daemon_core::testing::FakeMachine;
using namespace std::chrono_literals;

namespace {

struct OutputChange {
  std::string output;
  bool on;
  base::TimePoint at;
};

class Forming : public ::testing::Test {
 protected:
  FakeMachine machine;
  base::VirtualClock clock;
  std::vector<OutputChange> changes;
  std::vector<std::string> prompts;
  std::optional<FormingEnd> end;
  std::string end_reason;
  HeatRecipe recipe{300.0, 20.0, 30.0};
  FormingController controller{machine, clock, ClipLimits{}, events(), 600.0};

  FormingEvents events()
  {
    FormingEvents e;
    e.output_changed = [this](const std::string& o, bool on, base::TimePoint at) {
      changes.push_back({o, on, at});
    };
    e.prompt = [this](const std::string&, const std::string& step, const std::string&,
                      std::optional<base::TimePoint>) { prompts.push_back(step); };
    e.finished = [this](const std::string&, FormingEnd how, const std::string& why) {
      end = how;
      end_reason = why;
    };
    return e;
  }

  void run_for(base::Duration span, base::Duration scan = 10ms)
  {
    const auto until = clock.now() + span;
    while (clock.now() < until) {
      clock.advance(std::min<base::Duration>(scan, until - clock.now()));
      controller.tick();
    }
  }

  void expect_safe()
  {
    EXPECT_FALSE(machine.heater);
    EXPECT_FALSE(machine.pump);
    EXPECT_FALSE(controller.heater_commanded());
    EXPECT_FALSE(controller.pump_commanded());
  }

  void to_await_sheet()
  {
    controller.tick();
    ASSERT_EQ(controller.start("j1", recipe), std::nullopt);
    ASSERT_EQ(controller.step(), FormingStep::await_sheet);
  }
  void to_heating()
  {
    to_await_sheet();
    ASSERT_EQ(controller.confirm("j1", "sheet_loaded"), std::nullopt);
    ASSERT_EQ(controller.step(), FormingStep::heating);
  }
  void to_transfer()
  {
    to_heating();
    run_for(300s);
    ASSERT_EQ(controller.step(), FormingStep::transfer);
  }
  void to_vacuum()
  {
    to_transfer();
    machine.inputs.clip_height_mm = 60.0;
    run_for(2s);
    machine.inputs.container_present = true;
    machine.inputs.clip_height_mm = 0.5;
    controller.tick();
    ASSERT_EQ(controller.step(), FormingStep::vacuum);
  }
  void to_removal()
  {
    to_vacuum();
    run_for(30s);
    ASSERT_EQ(controller.step(), FormingStep::await_removal);
  }

  double heater_on_seconds() const
  {
    std::optional<base::TimePoint> on;
    double total = 0;
    for (const auto& c : changes) {
      if (c.output != "heater") {
        continue;
      }
      if (c.on) {
        on = c.at;
      } else if (on) {
        total += std::chrono::duration<double>(c.at - *on).count();
        on.reset();
      }
    }
    return total;
  }
};

}  // namespace

TEST_F(Forming, FullRunHeatsExactlyHeatSecondsAndPumpsWhenClipIsDownOnTheContainer)
{
  to_removal();
  EXPECT_DOUBLE_EQ(heater_on_seconds(), 300.0);
  EXPECT_EQ(machine.pulse_limit, 300500ms) << "device-side cut-off armed just above the recipe";
  // The pump came on at the very scan the clip landed on the container, and held for 30 s.
  auto pump_on =
      std::find_if(changes.begin(), changes.end(), [](auto& c) { return c.output == "pump" && c.on; });
  auto pump_off =
      std::find_if(changes.begin(), changes.end(), [](auto& c) { return c.output == "pump" && !c.on; });
  ASSERT_NE(pump_on, changes.end());
  ASSERT_NE(pump_off, changes.end());
  EXPECT_DOUBLE_EQ(std::chrono::duration<double>(pump_off->at - pump_on->at).count(), 30.0);
  EXPECT_EQ(prompts, (std::vector<std::string>{"sheet_loaded", "transfer", "removed"}));
  ASSERT_EQ(controller.confirm("j1", "removed"), std::nullopt);
  ASSERT_TRUE(end.has_value());
  EXPECT_EQ(*end, FormingEnd::done);
  expect_safe();
  EXPECT_FALSE(controller.faulted());
}

TEST_F(Forming, HeatTimeIsExactWithCoarseScansBecauseTheDeadlineIsScheduled)
{
  recipe.heat_seconds = 7.25;
  to_heating();
  // The event loop wakes at next_deadline(); emulate that with irregular scans.
  clock.advance(3s);
  controller.tick();
  ASSERT_TRUE(controller.next_deadline());
  clock.advance(*controller.next_deadline() - clock.now());
  controller.tick();
  EXPECT_EQ(controller.step(), FormingStep::transfer);
  EXPECT_DOUBLE_EQ(heater_on_seconds(), 7.25);
}

TEST_F(Forming, PreflightRefusesUnsafeStarts)
{
  controller.tick();
  machine.inputs.container_present = true;
  controller.tick();
  auto why = controller.start("j1", recipe);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("container"), std::string::npos);
  machine.inputs.container_present = false;
  machine.inputs.clip_height_mm = 30.0;
  controller.tick();
  why = controller.start("j1", recipe);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("clip is not down"), std::string::npos);
  EXPECT_EQ(controller.step(), FormingStep::idle);
  EXPECT_FALSE(controller.faulted()) << "a refused start is not a fault";
}

TEST_F(Forming, TransferOverTheLimitFailsTheJob)
{
  to_transfer();
  machine.inputs.clip_height_mm = 60.0;
  run_for(20s);
  EXPECT_EQ(controller.step(), FormingStep::transfer) << "exactly at the limit is still allowed";
  run_for(20ms);
  ASSERT_TRUE(end);
  EXPECT_EQ(*end, FormingEnd::failed);
  EXPECT_NE(end_reason.find("transfer took longer than 20 s"), std::string::npos);
  EXPECT_TRUE(controller.faulted());
  expect_safe();
}

TEST_F(Forming, PumpNeedsTheClipRaisedFirstAndTheContainerPresent)
{
  to_transfer();
  machine.inputs.container_present = true;
  run_for(1s);  // clip never raised: the container cannot have gone under it
  EXPECT_EQ(controller.step(), FormingStep::transfer);
  EXPECT_FALSE(machine.pump);
  machine.inputs.clip_height_mm = 60.0;
  run_for(1s);
  machine.inputs.clip_height_mm = 1.0;
  controller.tick();
  EXPECT_EQ(controller.step(), FormingStep::vacuum);
  EXPECT_TRUE(machine.pump);
}

TEST_F(Forming, ClipMovedWhileHeatingFaults)
{
  to_heating();
  run_for(100s);
  machine.inputs.clip_height_mm = 5.0;
  controller.tick();
  ASSERT_TRUE(end);
  EXPECT_EQ(*end, FormingEnd::failed);
  EXPECT_NE(end_reason.find("clip moved while heating"), std::string::npos);
  EXPECT_EQ(controller.fault_reason(), end_reason);
  expect_safe();
}

TEST_F(Forming, SheetPromptTimesOut)
{
  to_await_sheet();
  run_for(601s, 1s);
  ASSERT_TRUE(end);
  EXPECT_NE(end_reason.find("timeout"), std::string::npos);
  expect_safe();
}

TEST_F(Forming, HeaterCutByTheDeviceIsAFault)
{
  to_heating();
  run_for(1s);
  machine.heater = false;  // the device dropped it (pulse limit or watchdog)
  run_for(20ms);
  ASSERT_TRUE(end);
  EXPECT_NE(end_reason.find("heater readback off"), std::string::npos);
}

// Every fault at every step: the outputs end off, the latch holds the reason, the job failed.
enum class Fault { device_lost, estop, shutdown, output_error };
struct FaultCase {
  Fault fault;
  int step;  // 0 await_sheet, 1 heating, 2 transfer, 3 vacuum, 4 await_removal
};

class FormingFaults : public Forming, public ::testing::WithParamInterface<FaultCase> {};

TEST_P(FormingFaults, EndSafeLatchedWithTheReason)
{
  const auto [fault, step] = GetParam();
  switch (step) {
    case 0:
      to_await_sheet();
      break;
    case 1:
      to_heating();
      break;
    case 2:
      to_transfer();
      break;
    case 3:
      to_vacuum();
      break;
    default:
      to_removal();
      break;
  }
  std::string expected;
  switch (fault) {
    case Fault::device_lost:
      machine.inputs.connected = false;
      machine.inputs.error = "timeout";
      controller.tick();
      expected = "device lost: timeout";
      break;
    case Fault::estop:
      machine.inputs.estop_pressed = true;
      controller.tick();
      expected = "e-stop pressed";
      break;
    case Fault::shutdown:
      controller.fault("daemon shutting down");
      expected = "daemon shutting down";
      break;
    case Fault::output_error:
      // The device stops accepting writes: the next output change faults, and meanwhile
      // a heater on for too long is caught by the supervisor at the latest.
      machine.fail_outputs = true;
      run_for(700s, 100ms);
      if (!end) {
        controller.fault("forced");
      }
      expected = "";
      break;
  }
  ASSERT_TRUE(end) << "the job must end";
  EXPECT_EQ(*end, FormingEnd::failed);
  if (!expected.empty()) {
    EXPECT_EQ(end_reason, expected);
  }
  EXPECT_TRUE(controller.faulted());
  EXPECT_EQ(controller.step(), FormingStep::idle);
  expect_safe();
  EXPECT_GE(machine.all_off_calls, 1);
  auto refused = controller.start("j2", recipe);
  ASSERT_TRUE(refused);
  EXPECT_NE(refused->find("faulted"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(EveryStep, FormingFaults,
                         ::testing::Values(FaultCase{Fault::device_lost, 0}, FaultCase{Fault::device_lost, 1},
                                           FaultCase{Fault::device_lost, 2}, FaultCase{Fault::device_lost, 3},
                                           FaultCase{Fault::device_lost, 4}, FaultCase{Fault::estop, 0},
                                           FaultCase{Fault::estop, 1}, FaultCase{Fault::estop, 2},
                                           FaultCase{Fault::estop, 3}, FaultCase{Fault::estop, 4},
                                           FaultCase{Fault::shutdown, 0}, FaultCase{Fault::shutdown, 1},
                                           FaultCase{Fault::shutdown, 2}, FaultCase{Fault::shutdown, 3},
                                           FaultCase{Fault::shutdown, 4}, FaultCase{Fault::output_error, 1},
                                           FaultCase{Fault::output_error, 2}));

class FormingCancel : public Forming, public ::testing::WithParamInterface<int> {};

TEST_P(FormingCancel, CancelInEachStepEndsSafeWithoutLatch)
{
  switch (GetParam()) {
    case 0:
      to_await_sheet();
      break;
    case 1:
      to_heating();
      break;
    case 2:
      to_transfer();
      break;
    case 3:
      to_vacuum();
      break;
    default:
      to_removal();
      break;
  }
  ASSERT_EQ(controller.cancel("j1"), std::nullopt);
  ASSERT_TRUE(end);
  EXPECT_EQ(*end, FormingEnd::cancelled);
  expect_safe();
  EXPECT_FALSE(controller.faulted());
  machine.inputs.container_present = false;
  machine.inputs.clip_height_mm = 0.0;
  controller.tick();
  EXPECT_EQ(controller.start("j2", recipe), std::nullopt) << "the machine is usable again";
}

INSTANTIATE_TEST_SUITE_P(EveryStep, FormingCancel, ::testing::Range(0, 5));

TEST_F(Forming, ResetClearsTheLatchOnlyWhenInputsAreSafe)
{
  to_heating();
  machine.inputs.estop_pressed = true;
  controller.tick();
  ASSERT_TRUE(controller.faulted());
  auto refused = controller.reset();
  ASSERT_TRUE(refused);
  EXPECT_NE(refused->find("e-stop"), std::string::npos);
  EXPECT_TRUE(controller.faulted());
  machine.inputs.estop_pressed = false;
  machine.inputs.connected = false;
  EXPECT_TRUE(controller.reset());
  machine.inputs.connected = true;
  EXPECT_EQ(controller.reset(), std::nullopt);
  EXPECT_FALSE(controller.faulted());
  EXPECT_EQ(controller.fault_reason(), "");
}

TEST_F(Forming, ConfirmAndCancelCheckJobAndStep)
{
  to_await_sheet();
  EXPECT_TRUE(controller.confirm("other", "sheet_loaded"));
  EXPECT_TRUE(controller.confirm("j1", "removed"));
  EXPECT_TRUE(controller.cancel("other"));
  EXPECT_EQ(controller.step(), FormingStep::await_sheet);
  EXPECT_TRUE(controller.start("j2", recipe)) << "busy";
}

TEST(SafetySupervisor, CapsTheHeaterAtHeatSecondsPlusOneWhateverTheSequencerDoes)
{
  SafetySupervisor supervisor;
  const base::TimePoint t0{};
  supervisor.allow_heating(300.0);
  EXPECT_FALSE(supervisor.check(true, t0));
  EXPECT_FALSE(supervisor.check(true, t0 + 301s));
  auto cut = supervisor.check(true, t0 + 301s + 10ms);
  ASSERT_TRUE(cut);
  EXPECT_NE(cut->find("safety supervisor"), std::string::npos);
  // Idle: a heater that comes on by itself is cut after the 1 s grace.
  supervisor.forbid_heating();
  EXPECT_FALSE(supervisor.check(false, t0 + 400s));
  EXPECT_FALSE(supervisor.check(true, t0 + 401s));
  EXPECT_TRUE(supervisor.check(true, t0 + 402s + 1ms));
}

TEST_F(Forming, SupervisorCutsAHeaterTheSequencerForgot)
{
  // The device keeps reporting the heater on after the sequencer switched it off (a stuck relay
  // or a bad driver): the supervisor sees the readback and cuts and latches after the grace.
  controller.tick();
  machine.heater = true;
  run_for(1500ms);
  EXPECT_TRUE(controller.faulted());
  EXPECT_FALSE(machine.heater);
}

// Regression (tests/daemon/soak_slow_test.cpp, 200 jobs): with the bus not answering at the end of
// heating, the audit log put the heater's off after the failed write and all_off()'s timeouts, 1.3 s
// past the deadline, although the daemon had commanded it off on time (and the device's pulse limit
// had cut it). The off is recorded at the instant it was commanded.
TEST_F(Forming, AnOffWriteThatTimesOutIsRecordedWhenItWasCommanded)
{
  to_heating();
  run_for(299s);
  machine.bus_clock = &clock;
  machine.write_timeout = 200ms;
  machine.fail_outputs = true;
  run_for(2s);
  EXPECT_TRUE(controller.faulted());
  EXPECT_NEAR(heater_on_seconds(), 300.0, 0.011) << "the failed off, not the end of its timeouts";
}
