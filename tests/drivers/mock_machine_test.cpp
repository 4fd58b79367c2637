// The mock backend through the MachineIo interface: what the contract suite cannot express (link
// loss and reconnect backoff, the automatic operator, device-side safety on the virtual clock).
#include <atomic>
#include <thread>

#include <gtest/gtest.h>

#include "thermoform/drivers/mock.hpp"

namespace thermoform::drivers {
namespace {

using namespace std::chrono_literals;

TEST(MockMachine, DroppedLinkFailsFastThenReconnectsWithBackoff)
{
  base::VirtualClock clock;
  auto m = open_default_mock_machine(clock);
  EXPECT_EQ(m->connection(), ConnectionState::disconnected);  // lazy: not yet connected
  ASSERT_TRUE(m->scan().ok());
  EXPECT_EQ(m->connection(), ConnectionState::connected);
  m->drop_link();
  auto r = m->scan();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::disconnected);
  EXPECT_EQ(r.error().device, "mock");
  EXPECT_EQ(m->connection(), ConnectionState::reconnecting);
  // Within the 100 ms backoff the call fails without trying.
  auto fast = m->set_heater(true);
  ASSERT_FALSE(fast.ok());
  EXPECT_NE(fast.error().message.find("next reconnect attempt in"), std::string::npos)
      << fast.error().message;
  m->restore_link();
  clock.advance(50ms);
  EXPECT_FALSE(m->scan().ok());
  clock.advance(60ms);
  ASSERT_TRUE(m->scan().ok());
  EXPECT_EQ(m->connection(), ConnectionState::connected);
}

TEST(MockMachine, UnansweringDeviceTimesOutAndRecovers)
{
  base::VirtualClock clock;
  auto m = open_default_mock_machine(clock);
  ASSERT_TRUE(m->scan().ok());
  m->set_answering(false);
  auto r = m->scan();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::timeout);
  EXPECT_EQ(r.error().message, "mock: coils 0..1: no reply within the response timeout");
  EXPECT_EQ(m->connection(), ConnectionState::reconnecting);
  m->set_answering(true);
  clock.advance(100ms);
  EXPECT_TRUE(m->scan().ok());
}

TEST(MockMachine, BackoffDoublesUpToTheMaximum)
{
  base::VirtualClock clock;
  auto m = open_default_mock_machine(clock);
  m->drop_link();
  auto t0 = clock.now();
  std::vector<base::Duration> attempts;
  // Poll every 10 ms for 20 s; record when a connect attempt was really made (message differs).
  for (int i = 0; i < 2000; ++i) {
    auto r = m->scan();
    ASSERT_FALSE(r.ok());
    if (r.error().message.find("next reconnect attempt") == std::string::npos) {
      attempts.push_back(clock.now() - t0);
    }
    clock.advance(10ms);
  }
  ASSERT_GE(attempts.size(), 6U);
  // 0, +100, +200, +400, +800, +1600, +3200, +5000 (max), ...
  EXPECT_EQ(attempts[1] - attempts[0], 100ms);
  EXPECT_EQ(attempts[2] - attempts[1], 200ms);
  EXPECT_EQ(attempts[3] - attempts[2], 400ms);
  EXPECT_EQ(attempts.back() - attempts[attempts.size() - 2], 5000ms);
}

TEST(MockMachine, WatchdogIsWrittenOnConnect)
{
  base::VirtualClock clock;
  auto m = open_default_mock_machine(clock);
  ASSERT_TRUE(m->scan().ok());
  EXPECT_EQ(m->former().state().watchdog_timeout, 1000ms);
  ASSERT_TRUE(m->arm_heater_pulse_limit(301s).ok());
  EXPECT_EQ(m->former().state().pulse_limit, 301s);
  EXPECT_FALSE(m->arm_heater_pulse_limit(-1s).ok());
}

TEST(MockMachine, ArmedPulseLimitSurvivesAReconnect)
{
  base::VirtualClock clock;
  auto m = open_default_mock_machine(clock);
  ASSERT_TRUE(m->arm_heater_pulse_limit(5s).ok());
  ASSERT_TRUE(m->former().write_register(1, 0) == 0);  // as if the device had rebooted
  m->drop_link();
  EXPECT_FALSE(m->scan().ok());
  m->restore_link();
  clock.advance(200ms);
  ASSERT_TRUE(m->scan().ok());
  EXPECT_EQ(m->former().state().pulse_limit, 5s);
}

TEST(MockMachine, FullJobWithTheAutomaticOperator)
{
  base::VirtualClock clock;
  OperatorBehaviour b;
  b.mode = OperatorBehaviour::Mode::automatic;
  auto m = open_default_mock_machine(clock, {}, b);
  auto geometry = m->clip_geometry();
  ASSERT_TRUE(m->scan().ok());
  ASSERT_TRUE(m->arm_heater_pulse_limit(310s).ok());
  ASSERT_TRUE(m->set_heater(true).ok());
  for (int i = 0; i < 300 * 50; ++i) {  // 300 s at 50 Hz
    clock.advance(20ms);
    ASSERT_TRUE(m->scan().ok());
  }
  ASSERT_TRUE(m->set_heater(false).ok());
  InputSnapshot s;
  int scans = 0;
  do {
    clock.advance(20ms);
    auto r = m->scan();
    ASSERT_TRUE(r.ok());
    s = *r;
  } while (!(s.container_present && geometry.is_down(s.clip_height_mm)) && ++scans < 1000);
  EXPECT_LT(scans, 1000);
  EXPECT_GT(*s.sheet_temp_c, 100.0);
  ASSERT_TRUE(m->set_pump(true).ok());
  for (int i = 0; i < 100; ++i) {
    clock.advance(20ms);
    s = *m->scan();
  }
  EXPECT_GT(*s.vacuum_kpa, 50.0);
  EXPECT_TRUE(m->all_off().ok());
}

TEST(MockMachine, DescribeNamesTheMachineAndDevice)
{
  base::VirtualClock clock;
  auto m = open_default_mock_machine(clock);
  EXPECT_EQ(m->describe(), "mock former: mock");
  EXPECT_TRUE(m->has(Signal::vacuum_kpa));
  EXPECT_TRUE(m->has_device_safety());
}

TEST(MockMachine, OpenMachineReturnsAMockForAMockConfig)
{
  base::VirtualClock clock;
  auto io = open_machine(load_device_config(THERMOFORM_SOURCE_DIR "/config/devices/mock.json"), clock);
  EXPECT_NE(dynamic_cast<MockMachine*>(io.get()), nullptr);
}

}  // namespace
}  // namespace thermoform::drivers

namespace thermoform::drivers {
namespace {

// The daemon's scan loop runs in one thread while tests (or the demo's operator) poke the simulation
// from another; run under -fsanitize=thread this checks the locking.
TEST(MockMachine, ScanLoopAndTestThreadMayRunConcurrently)
{
  base::VirtualClock clock;
  auto m = open_default_mock_machine(clock);
  std::atomic<bool> done{false};
  std::atomic<bool> scanning{false};
  std::thread poker([&] {
    // Start only once the scan loop runs, or the poker may finish before a single scan.
    while (!scanning) {
      std::this_thread::yield();
    }
    for (int i = 0; i < 200; ++i) {
      m->former().set_estop(i % 2 == 0);
      m->machine_operator().request(OperatorAction::prepare_heating);
      (void)apply_former_command(m->former(), "jump-clip 5");
      m->set_answering(i % 7 != 0);
      clock.advance(std::chrono::milliseconds(3));
    }
    done = true;
  });
  int scans = 0;
  while (!done) {
    (void)m->scan();
    (void)m->set_heater(false);
    ++scans;
    scanning = true;
    clock.advance(std::chrono::milliseconds(1));
  }
  poker.join();
  m->set_answering(true);
  m->former().set_estop(false);
  clock.advance(std::chrono::seconds(1));
  auto r = m->scan();
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_FALSE(r->estop_pressed);
  EXPECT_GT(scans, 0);
}

// Regression (tests/daemon/soak_slow_test.cpp): a connection drop swallowed the pump's off write, the
// device kept the pump running, and every scan after reported a stuck relay, so the daemon's latch
// could never be cleared. The off is now written again by the scan that sees the mismatch.
TEST(MockMachine, AnOffWriteLostInAConnectionDropIsWrittenAgain)
{
  base::VirtualClock clock;
  auto m = open_default_mock_machine(clock);
  ASSERT_TRUE(m->scan().ok());
  ASSERT_TRUE(m->set_pump(true).ok());
  m->drop_link();
  EXPECT_FALSE(m->set_pump(false).ok());
  ASSERT_TRUE(m->former().state().pump_commanded) << "the off never reached the device";
  m->restore_link();
  clock.advance(200ms);
  auto mismatch = m->scan();
  ASSERT_FALSE(mismatch.ok());
  EXPECT_EQ(mismatch.error().code, ErrorCode::output_mismatch);
  EXPECT_FALSE(m->former().state().pump_commanded) << "the scan wrote the off again";
  clock.advance(10ms);
  auto next = m->scan();
  ASSERT_TRUE(next.ok()) << next.error().message;
  EXPECT_FALSE(next->pump_on);
}

}  // namespace
}  // namespace thermoform::drivers
