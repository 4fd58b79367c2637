#include "thermoform/drivers/simulated_former.hpp"

#include <vector>

#include <gtest/gtest.h>

#include "thermoform/drivers/modbus_map.hpp"

namespace thermoform::drivers {
namespace {

using namespace std::chrono_literals;
namespace mm = modbus_map;

class Former : public ::testing::Test {
 protected:
  Former() : former_(clock_)
  {
    former_.set_event_sink([this](const FormerEvent& e) { events_.push_back(e); });
  }
  const FormerEvent* find(const std::string& name, double value) const
  {
    for (const auto& e : events_) {
      if (e.name == name && e.value == value) {
        return &e;
      }
    }
    return nullptr;
  }
  OperatorBehaviour behaviour(OperatorBehaviour::Mode mode = OperatorBehaviour::Mode::prompted)
  {
    OperatorBehaviour b;
    b.mode = mode;
    return b;
  }
  base::VirtualClock clock_;
  SimulatedFormer former_;
  std::vector<FormerEvent> events_;
};

TEST_F(Former, OutOfMapAddressesAnswerIllegalDataAddress)
{
  std::uint8_t bits[4];
  std::uint16_t words[8];
  EXPECT_EQ(former_.read_coils(0, 2, bits), 0);
  EXPECT_EQ(former_.read_coils(1, 2, bits), 2);
  EXPECT_EQ(former_.read_discrete_inputs(2, 1, bits), 2);
  EXPECT_EQ(former_.read_input_registers(0, mm::input_register_count, words), 0);
  EXPECT_EQ(former_.read_input_registers(0, mm::input_register_count + 1, words), 2);
  EXPECT_EQ(former_.write_coil(2, true), 2);
  EXPECT_EQ(former_.write_register(7, 1), 2);
  EXPECT_EQ(former_.write_register(mm::holding_clear_status, 5), 3);
}

TEST_F(Former, PulseLimitCutsAtTheExactInstantEvenInOneBigStep)
{
  auto t0 = clock_.now();
  ASSERT_EQ(former_.write_register(mm::holding_heater_pulse_limit, 25), 0);  // 2.5 s
  ASSERT_EQ(former_.write_coil(mm::coil_heater, true), 0);
  clock_.advance(10s);
  auto s = former_.state();
  EXPECT_FALSE(s.heater_relay);
  EXPECT_EQ(s.status_bits & mm::status_pulse_limit_reached, mm::status_pulse_limit_reached);
  const FormerEvent* off = find("heater", 0);
  ASSERT_NE(off, nullptr);
  EXPECT_EQ(off->at - t0, 2500ms);
  EXPECT_EQ(off->detail, "pulse_limit");
  EXPECT_EQ(former_.write_coil(mm::coil_heater, true), 4);  // latched
  EXPECT_EQ(former_.write_coil(mm::coil_pump, true), 0);    // the pump is not
  ASSERT_EQ(former_.write_register(mm::holding_clear_status, 1), 0);
  EXPECT_EQ(former_.write_coil(mm::coil_heater, true), 0);
}

TEST_F(Former, WatchdogTripsAfterTheTimeoutSinceTheLastRequest)
{
  auto t0 = clock_.now();
  ASSERT_EQ(former_.write_register(mm::holding_watchdog_timeout_ms, 500), 0);
  ASSERT_EQ(former_.write_coil(mm::coil_heater, true), 0);
  std::uint16_t w[5];
  for (int i = 0; i < 10; ++i) {  // polled every 400 ms: never trips
    clock_.advance(400ms);
    ASSERT_EQ(former_.read_input_registers(0, 5, w), 0);
    ASSERT_EQ(w[mm::register_status], 0);
  }
  clock_.advance(2s);
  EXPECT_FALSE(former_.state().heater_relay);
  const FormerEvent* trip = find("watchdog_tripped", 1);
  ASSERT_NE(trip, nullptr);
  EXPECT_EQ(trip->at - t0, 4500ms);
  ASSERT_EQ(former_.read_input_registers(0, 5, w), 0);
  EXPECT_EQ(w[mm::register_status], mm::status_watchdog_tripped);
  EXPECT_EQ(former_.write_coil(mm::coil_pump, true), 4);
}

TEST_F(Former, RegistersFollowTheMap)
{
  former_.jump_clip(12.34);
  ASSERT_EQ(former_.write_coil(mm::coil_heater, true), 0);
  clock_.advance(1500ms);
  std::uint16_t w[5];
  ASSERT_EQ(former_.read_input_registers(0, 5, w), 0);
  EXPECT_EQ(w[mm::register_clip_height], 123);
  EXPECT_EQ(w[mm::register_heater_pulse], 15);
  EXPECT_GT(static_cast<std::int16_t>(w[mm::register_sheet_temp]), 200);  // > 20.0 C
  ASSERT_EQ(former_.write_register(mm::holding_watchdog_timeout_ms, 1234), 0);
  ASSERT_EQ(former_.write_register(mm::holding_heater_pulse_limit, 3000), 0);
  ASSERT_EQ(former_.read_holding_registers(0, 3, w), 0);
  EXPECT_EQ(w[0], 1234);
  EXPECT_EQ(w[1], 3000);
}

TEST(FormerSensor, NoSheetSensorReads0x8000)
{
  base::VirtualClock clock;
  FormerParams p;
  p.has_sheet_temp_sensor = false;
  SimulatedFormer former(clock, p);
  std::uint16_t w[5];
  ASSERT_EQ(former.read_input_registers(0, 5, w), 0);
  EXPECT_EQ(w[mm::register_sheet_temp], mm::no_sensor);
}

TEST_F(Former, PromptedOperatorTakesReactionMoveLoadMove)
{
  former_.machine_operator().set_behaviour(behaviour());
  auto t0 = clock_.now();
  former_.machine_operator().request(OperatorAction::raise_clip_load_container_lower_clip);
  // 1 s reaction + 0.8 s up + 2 s load + 0.8 s down
  clock_.advance(1400ms);
  EXPECT_NEAR(former_.state().clip_height_mm, 40.0, 0.5);
  clock_.advance(1000ms);
  EXPECT_NEAR(former_.state().clip_height_mm, 80.0, 1e-6);
  EXPECT_FALSE(former_.state().container_present);
  clock_.advance(10s);
  auto s = former_.state();
  EXPECT_TRUE(s.container_present);
  EXPECT_NEAR(s.clip_height_mm, 0.0, 1e-9);
  EXPECT_FALSE(s.operator_busy);
  const FormerEvent* loaded = find("container_present", 1);
  ASSERT_NE(loaded, nullptr);
  EXPECT_EQ(loaded->at - t0, 3800ms);
  const FormerEvent* down = find("clip_height_mm", 0);
  ASSERT_NE(down, nullptr);
  EXPECT_EQ(down->at - t0, 4600ms);
}

TEST_F(Former, TooSlowOperatorTakesSlownessTimesLonger)
{
  auto b = behaviour();
  b.slowness = 3.0;
  former_.machine_operator().set_behaviour(b);
  former_.machine_operator().request(OperatorAction::raise_clip_load_container_lower_clip);
  clock_.advance(13s);
  EXPECT_TRUE(former_.state().operator_busy);
  clock_.advance(1s);  // 3 * 4.6 = 13.8 s
  EXPECT_FALSE(former_.state().operator_busy);
  EXPECT_TRUE(former_.state().container_present);
}

TEST_F(Former, OperatorWhoNeverComesDoesNothing)
{
  auto b = behaviour(OperatorBehaviour::Mode::automatic);
  b.never_comes = true;
  former_.machine_operator().set_behaviour(b);
  former_.machine_operator().request(OperatorAction::raise_clip_load_container_lower_clip);
  ASSERT_EQ(former_.write_coil(mm::coil_heater, true), 0);
  clock_.advance(10s);
  ASSERT_EQ(former_.write_coil(mm::coil_heater, false), 0);
  clock_.advance(600s);
  auto s = former_.state();
  EXPECT_FALSE(s.container_present);
  EXPECT_EQ(s.clip_height_mm, 0.0);
  EXPECT_FALSE(s.operator_busy);
}

TEST_F(Former, AutomaticOperatorFollowsTheSequenceFromMachineState)
{
  former_.machine_operator().set_behaviour(behaviour(OperatorBehaviour::Mode::automatic));
  ASSERT_EQ(former_.write_coil(mm::coil_heater, true), 0);
  clock_.advance(300s);
  ASSERT_EQ(former_.write_coil(mm::coil_heater, false), 0);
  clock_.advance(10s);
  auto s = former_.state();
  EXPECT_TRUE(s.container_present);
  EXPECT_EQ(s.clip_height_mm, 0.0);
  ASSERT_EQ(former_.write_coil(mm::coil_pump, true), 0);
  clock_.advance(5s);
  EXPECT_GT(former_.state().vacuum_kpa, 70.0);  // sealed under the clip
  ASSERT_EQ(former_.write_coil(mm::coil_pump, false), 0);
  clock_.advance(10s);
  s = former_.state();
  EXPECT_FALSE(s.container_present);  // part removed
  EXPECT_GE(s.clip_height_mm, 60.0);
}

TEST_F(Former, DisturbingOperatorLiftsTheClipDuringHeating)
{
  auto b = behaviour();
  b.disturb_after_seconds = 100.0;
  b.disturb_lift_mm = 30.0;
  former_.machine_operator().set_behaviour(b);
  ASSERT_EQ(former_.write_coil(mm::coil_heater, true), 0);
  clock_.advance(99s);
  EXPECT_EQ(former_.state().clip_height_mm, 0.0);
  clock_.advance(2s);  // 100 s + reaction-free 0.3 s lift
  EXPECT_NEAR(former_.state().clip_height_mm, 30.0, 1e-6);
  clock_.advance(10s);
  EXPECT_NEAR(former_.state().clip_height_mm, 0.0, 1e-6);
}

TEST_F(Former, EstopForcesOffAndStuckRelayStaysOn)
{
  ASSERT_EQ(former_.write_coil(mm::coil_heater, true), 0);
  ASSERT_EQ(former_.write_coil(mm::coil_pump, true), 0);
  former_.set_estop(true);
  auto s = former_.state();
  EXPECT_FALSE(s.heater_relay);
  EXPECT_FALSE(s.pump_relay);
  EXPECT_EQ(former_.write_coil(mm::coil_pump, true), 4);
  former_.set_estop(false);
  former_.set_heater_stuck(true);
  std::uint8_t bits[2];
  ASSERT_EQ(former_.read_coils(0, 2, bits), 0);
  EXPECT_EQ(bits[0], 1);
}

TEST_F(Former, CommandLanguage)
{
  EXPECT_EQ(apply_former_command(former_, "estop on"), "ok");
  EXPECT_TRUE(former_.state().estop_pressed);
  EXPECT_EQ(apply_former_command(former_, "jump-clip 55"), "ok");
  EXPECT_NEAR(former_.state().clip_height_mm, 55.0, 1e-9);
  EXPECT_EQ(apply_former_command(former_, "jump-clip high")->rfind("error: jump-clip", 0), 0U);
  EXPECT_EQ(apply_former_command(former_, "exception 12")->rfind("error: exception", 0), 0U);
  EXPECT_EQ(apply_former_command(former_, "operator dance")->rfind("error: operator: unknown action", 0), 0U);
  EXPECT_EQ(apply_former_command(former_, "estop sideways")->rfind("error: estop", 0), 0U);
  EXPECT_EQ(apply_former_command(former_, "drop-connection"), std::nullopt);
  auto state = apply_former_command(former_, "state");
  ASSERT_TRUE(state);
  EXPECT_NE(state->find("\"estop\":true"), std::string::npos) << *state;
}

}  // namespace
}  // namespace thermoform::drivers
