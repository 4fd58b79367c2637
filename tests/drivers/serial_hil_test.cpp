// The serial clip-height sensor over a socat pty pair: one end is the "sensor" (this test writes
// lines), the other is read by SerialClipSensor.
#include <fcntl.h>
#include <unistd.h>

#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "thermoform/drivers/serial.hpp"

#include "support/process.hpp"

namespace thermoform::drivers::testing {
namespace {

using namespace std::chrono_literals;

class SerialSensor : public ::testing::Test {
 protected:
  void SetUp() override
  {
    if (!find_program("socat")) {
      GTEST_SKIP() << "socat is not installed (apt-get install socat)";
    }
    pty_ = std::make_unique<PtyPair>(dir_.path());
    fd_ = open(pty_->a().c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
    ASSERT_GE(fd_, 0);
    spec_.driver = DriverKind::serial_clip_sensor;
    spec_.serial_port = pty_->b();
    spec_.baud = 115200;
    spec_.stale_after = 200ms;
  }
  void TearDown() override
  {
    if (fd_ >= 0) {
      close(fd_);
    }
  }
  void send(const std::string& text)
  {
    ASSERT_EQ(write(fd_, text.data(), text.size()), static_cast<ssize_t>(text.size()));
  }
  /// Polls until a reading equal to `mm` arrives (or 2 s pass).
  Result<double> poll_until(SerialClipSensor& s, double mm)
  {
    Result<double> r = s.clip_height_mm();
    for (auto end = std::chrono::steady_clock::now() + 2s; std::chrono::steady_clock::now() < end;) {
      EXPECT_TRUE(s.poll().ok());
      r = s.clip_height_mm();
      if (r.ok() && *r == mm) {
        break;
      }
      std::this_thread::sleep_for(5ms);
    }
    return r;
  }
  TempDir dir_;
  std::unique_ptr<PtyPair> pty_;
  int fd_ = -1;
  DeviceSpec spec_;
  base::SteadyClock clock_;
};

TEST_F(SerialSensor, StreamsHeightsIgnoresBadLinesAndGoesStale)
{
  SerialClipSensor sensor(spec_, clock_);
  auto opened = sensor.poll();
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  EXPECT_EQ(sensor.connection(), ConnectionState::connected);
  send("H 12.5\n");
  auto r = poll_until(sensor, 12.5);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(*r, 12.5);
  // Split across writes, with checksum and CRLF.
  std::string body = "H 80.0";
  send(body.substr(0, 3));
  ASSERT_TRUE(sensor.poll().ok());
  send(body.substr(3) + "*" + clip_line_checksum(body) + "\r\n");
  r = poll_until(sensor, 80.0);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, 80.0);
  send("H 99.9*00\nGARBAGE\n");
  std::this_thread::sleep_for(50ms);
  ASSERT_TRUE(sensor.poll().ok());
  EXPECT_EQ(sensor.bad_lines(), 2);
  EXPECT_EQ(*sensor.clip_height_mm(), 80.0);  // bad lines do not overwrite
  std::this_thread::sleep_for(300ms);         // the sensor falls silent
  ASSERT_TRUE(sensor.poll().ok());
  auto stale = sensor.clip_height_mm();
  ASSERT_FALSE(stale.ok());
  EXPECT_EQ(stale.error().code, ErrorCode::stale);
  EXPECT_NE(stale.error().message.find("last bad line: \"GARBAGE\""), std::string::npos)
      << stale.error().message;
}

}  // namespace
}  // namespace thermoform::drivers::testing

// A whole machine from config/devices/gpio.json: relays and switches on GPIO (through the seam, no
// chip here), the clip height from the serial sensor over a pty. GPIO has no device-side pulse limit,
// so the HAL enforces it on the host.
#include "thermoform/drivers/gpio.hpp"

namespace thermoform::drivers::testing {
namespace {

class FakeLevels final : public GpioLines {
 public:
  explicit FakeLevels(std::map<int, bool>& levels) : levels_(levels) {}
  Status request_output(int offset, bool level) override
  {
    levels_[offset] = level;
    return {};
  }
  Status request_input(int /*offset*/) override { return {}; }
  Result<bool> get_level(int offset) override { return levels_[offset]; }
  Status set_level(int offset, bool level) override
  {
    levels_[offset] = level;
    return {};
  }

 private:
  std::map<int, bool>& levels_;
};

TEST_F(SerialSensor, GpioAndSerialMachineScansAndEnforcesTheHostPulseLimit)
{
  DeviceConfig config = load_device_config(THERMOFORM_SOURCE_DIR "/config/devices/gpio.json");
  for (auto& d : config.devices) {
    if (d.driver == DriverKind::serial_clip_sensor) {
      d.serial_port = pty_->b();
    }
  }
  std::map<int, bool> levels{{22, true}, {23, false}};  // e-stop (active-low) released, no container
  GpioOpener opener = [&](const DeviceSpec&) -> Result<std::unique_ptr<GpioLines>> {
    return std::unique_ptr<GpioLines>(std::make_unique<FakeLevels>(levels));
  };
  auto io = open_machine(config, clock_, opener);
  EXPECT_FALSE(io->has_device_safety());
  EXPECT_FALSE(io->has(Signal::sheet_temp_c));
  send("H 3.5\n");
  Result<InputSnapshot> s = io->scan();
  for (auto end = std::chrono::steady_clock::now() + 2s; !s.ok() && std::chrono::steady_clock::now() < end;) {
    std::this_thread::sleep_for(10ms);
    s = io->scan();
  }
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->clip_height_mm, 3.5);
  EXPECT_FALSE(s->estop_pressed);
  EXPECT_FALSE(s->sheet_temp_c.has_value());
  EXPECT_TRUE(levels[17]);  // active-low heater relay off
  auto armed = io->arm_heater_pulse_limit(150ms);
  ASSERT_FALSE(armed.ok());
  EXPECT_EQ(armed.error().code, ErrorCode::unsupported);
  ASSERT_TRUE(io->set_heater(true).ok());
  EXPECT_FALSE(levels[17]);
  std::this_thread::sleep_for(200ms);
  send("H 3.5\n");
  std::this_thread::sleep_for(20ms);
  s = io->scan();
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(s->pulse_limit_reached);
  EXPECT_FALSE(s->heater_on);
  EXPECT_TRUE(levels[17]);  // cut by the host-side limit
  EXPECT_FALSE(io->set_heater(true).ok());
  ASSERT_TRUE(io->clear_latched_faults().ok());
  EXPECT_TRUE(io->set_heater(true).ok());
  EXPECT_TRUE(io->all_off().ok());
  EXPECT_TRUE(levels[17]);
}

}  // namespace
}  // namespace thermoform::drivers::testing
