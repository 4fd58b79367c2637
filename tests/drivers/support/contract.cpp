#include "contract.hpp"

#include <chrono>

namespace thermoform::drivers::testing {

using namespace std::chrono_literals;

void MachineContract::SetUp()
{
  backend_ = GetParam().make();
  if (backend_ == nullptr) {
    GTEST_SKIP() << GetParam().name << " backend cannot run here (see the test log for why)";
  }
}

InputSnapshot MachineContract::scan_ok()
{
  auto r = backend_->io().scan();
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return r.ok() ? *r : InputSnapshot{};
}

InputSnapshot MachineContract::scan_for(base::Duration total, base::Duration step)
{
  InputSnapshot last = scan_ok();
  for (base::Duration t{}; t < total; t += step) {
    backend_->elapse(step);
    last = scan_ok();
  }
  return last;
}

InputSnapshot MachineContract::scan_until(const std::function<bool(const InputSnapshot&)>& pred,
                                          base::Duration limit)
{
  InputSnapshot last = scan_ok();
  for (base::Duration t{}; t < limit && !pred(last); t += 50ms) {
    backend_->elapse(50ms);
    last = scan_ok();
  }
  return last;
}

GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(MachineContract);

TEST_P(MachineContract, FirstScanReportsTheRestingMachine)
{
  auto s = scan_ok();
  EXPECT_EQ(backend_->io().connection(), ConnectionState::connected);
  EXPECT_NEAR(s.clip_height_mm, 0.0, 0.05);
  EXPECT_FALSE(s.container_present);
  EXPECT_FALSE(s.estop_pressed);
  EXPECT_FALSE(s.heater_on);
  EXPECT_FALSE(s.pump_on);
  EXPECT_FALSE(s.watchdog_tripped);
  EXPECT_FALSE(s.pulse_limit_reached);
  ASSERT_TRUE(backend_->io().has(Signal::sheet_temp_c));
  ASSERT_TRUE(s.sheet_temp_c.has_value());
  EXPECT_NEAR(*s.sheet_temp_c, 20.0, 0.5);
}

TEST_P(MachineContract, OutputsReadBackAndThePulseTimeGrows)
{
  ASSERT_TRUE(backend_->io().set_heater(true).ok());
  auto s = scan_for(1s, 100ms);
  EXPECT_TRUE(s.heater_on);
  EXPECT_FALSE(s.pump_on);
  EXPECT_GE(s.heater_pulse_seconds, 0.9);
  EXPECT_LT(s.heater_pulse_seconds, 3.0);
  ASSERT_TRUE(backend_->io().set_pump(true).ok());
  ASSERT_TRUE(backend_->io().set_heater(false).ok());
  s = scan_ok();
  EXPECT_FALSE(s.heater_on);
  EXPECT_TRUE(s.pump_on);
  EXPECT_EQ(s.heater_pulse_seconds, 0.0);
  ASSERT_TRUE(backend_->io().all_off().ok());
  EXPECT_FALSE(scan_ok().pump_on);
}

TEST_P(MachineContract, HeatingWarmsTheSheet)
{
  ASSERT_TRUE(backend_->io().set_heater(true).ok());
  auto s = scan_for(5s, 250ms);
  ASSERT_TRUE(s.sheet_temp_c.has_value());
  EXPECT_GT(*s.sheet_temp_c, 22.0);
}

TEST_P(MachineContract, PulseLimitCutsTheHeaterWhileTheHostKeepsItOn)
{
  ASSERT_TRUE(backend_->io().arm_heater_pulse_limit(1s).ok());
  ASSERT_TRUE(backend_->io().set_heater(true).ok());
  auto s = scan_for(500ms, 100ms);
  EXPECT_TRUE(s.heater_on);
  s = scan_until([](const InputSnapshot& x) { return !x.heater_on; }, 3s);
  EXPECT_FALSE(s.heater_on);
  EXPECT_TRUE(s.pulse_limit_reached);
  auto again = backend_->io().set_heater(true);
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().code, ErrorCode::device_exception);
  EXPECT_NE(again.error().message.find("pulse limit reached"), std::string::npos) << again.error().message;
  ASSERT_TRUE(backend_->io().clear_latched_faults().ok());
  ASSERT_TRUE(backend_->io().arm_heater_pulse_limit(base::Duration::zero()).ok());
  EXPECT_TRUE(backend_->io().set_heater(true).ok());
  EXPECT_TRUE(scan_ok().heater_on);
}

TEST_P(MachineContract, WatchdogCutsOutputsWhenTheHostFallsSilent)
{
  ASSERT_TRUE(backend_->io().set_heater(true).ok());
  ASSERT_TRUE(backend_->io().set_pump(true).ok());
  backend_->elapse(backend_->watchdog_timeout() / 2);
  EXPECT_TRUE(scan_ok().heater_on);  // still fed
  backend_->elapse(backend_->watchdog_timeout() * 3 / 2);
  auto s = scan_ok();
  EXPECT_TRUE(s.watchdog_tripped);
  EXPECT_FALSE(s.heater_on);
  EXPECT_FALSE(s.pump_on);
  auto again = backend_->io().set_pump(true);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().message.find("watchdog tripped"), std::string::npos) << again.error().message;
  ASSERT_TRUE(backend_->io().clear_latched_faults().ok());
  EXPECT_FALSE(scan_ok().watchdog_tripped);
  EXPECT_TRUE(backend_->io().set_pump(true).ok());
}

TEST_P(MachineContract, EstopForcesOutputsOffAndRefusesThem)
{
  ASSERT_TRUE(backend_->io().set_heater(true).ok());
  ASSERT_EQ(backend_->control("estop on"), "ok");
  auto s = scan_ok();
  EXPECT_TRUE(s.estop_pressed);
  EXPECT_FALSE(s.heater_on);
  auto again = backend_->io().set_heater(true);
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().code, ErrorCode::device_exception);
  EXPECT_NE(again.error().message.find("e-stop pressed"), std::string::npos) << again.error().message;
  ASSERT_EQ(backend_->control("estop off"), "ok");
  EXPECT_FALSE(scan_ok().estop_pressed);
  EXPECT_TRUE(backend_->io().set_heater(true).ok());
}

TEST_P(MachineContract, StuckHeaterIsAnOutputMismatch)
{
  ASSERT_EQ(backend_->control("stick-heater on"), "ok");
  ASSERT_TRUE(backend_->io().set_heater(false).ok());
  auto r = backend_->io().scan();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::output_mismatch);
  EXPECT_NE(r.error().message.find("coil 0 (heater)"), std::string::npos) << r.error().message;
}

TEST_P(MachineContract, ExceptionRepliesAreNamedAndRecover)
{
  ASSERT_EQ(backend_->control("exception 2"), "ok");
  auto r = backend_->io().scan();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::device_exception);
  EXPECT_EQ(r.error().detail_code, 2);
  EXPECT_NE(r.error().message.find("exception 2 ILLEGAL DATA ADDRESS"), std::string::npos)
      << r.error().message;
  ASSERT_EQ(backend_->control("exception 0"), "ok");
  scan_ok();
  EXPECT_EQ(backend_->io().connection(), ConnectionState::connected);
}

TEST_P(MachineContract, PromptedOperatorLoadsTheContainerAndLowersTheClip)
{
  ASSERT_EQ(backend_->control("operator raise_clip_load_container_lower_clip"), "ok");
  auto geometry = backend_->io().clip_geometry();
  bool saw_raised = false;
  auto s = scan_until(
      [&](const InputSnapshot& x) {
        saw_raised |= geometry.is_raised(x.clip_height_mm);
        return saw_raised && x.container_present && geometry.is_down(x.clip_height_mm);
      },
      20s);
  EXPECT_TRUE(saw_raised);
  EXPECT_TRUE(s.container_present);
  EXPECT_TRUE(geometry.is_down(s.clip_height_mm)) << s.clip_height_mm;
}

TEST_P(MachineContract, JumpAndFreezeOfTheClipShowInTheScan)
{
  ASSERT_EQ(backend_->control("jump-clip 42.5"), "ok");
  EXPECT_NEAR(scan_ok().clip_height_mm, 42.5, 0.05);
  ASSERT_EQ(backend_->control("freeze-clip on"), "ok");
  ASSERT_EQ(backend_->control("jump-clip 10"), "ok");
  EXPECT_NEAR(scan_ok().clip_height_mm, 10.0, 0.05);  // a jump moves the frozen reading too
  ASSERT_EQ(backend_->control("operator raise_clip_load_container_lower_clip"), "ok");
  auto s = scan_for(3s, 250ms);
  EXPECT_NEAR(s.clip_height_mm, 10.0, 0.05);  // frozen while the operator cranks
}

}  // namespace thermoform::drivers::testing
