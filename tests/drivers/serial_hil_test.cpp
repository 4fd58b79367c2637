// The serial clip-height sensor over a socat pty pair: one end is the "sensor" (this test writes
// lines), the other is read by SerialClipSensor.
#include <fcntl.h>
#include <unistd.h>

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
  SteadyClock clock_;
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
