#include "thermoform/drivers/serial.hpp"

#include <gtest/gtest.h>

namespace thermoform::drivers {
namespace {

TEST(ClipLine, ParsesHeightsWithAndWithoutChecksum)
{
  std::string problem;
  EXPECT_EQ(parse_clip_line("H 123.4\n", &problem), 123.4);
  EXPECT_EQ(parse_clip_line("H 0\r\n", &problem), 0.0);
  std::string body = "H 57.25";
  EXPECT_EQ(parse_clip_line(body + "*" + clip_line_checksum(body), &problem), 57.25);
  EXPECT_EQ(clip_line_checksum("H 123.4"), "42");  // the example in docs/drivers.md
}

TEST(ClipLine, RejectsWithAReason)
{
  std::string problem;
  EXPECT_FALSE(parse_clip_line("H 123.4*00", &problem));
  EXPECT_EQ(problem, "checksum 00 expected 42");
  EXPECT_FALSE(parse_clip_line("X 12", &problem));
  EXPECT_EQ(problem, "\"X 12\" is not \"H <mm>\"");
  EXPECT_FALSE(parse_clip_line("H twelve", &problem));
  EXPECT_EQ(problem, "\"twelve\" is not a height in mm");
  EXPECT_FALSE(parse_clip_line("H 12.5mm", &problem));
  EXPECT_FALSE(parse_clip_line("H 1e9", &problem));
  EXPECT_FALSE(parse_clip_line("", &problem));
}

TEST(SerialPorts, ListingWorksEvenWithNoPorts)
{
  auto ports = list_serial_ports();
  ASSERT_TRUE(ports.ok()) << ports.error().message;
  for (const auto& p : *ports) {
    EXPECT_EQ(p.path.rfind("/dev/", 0), 0U) << p.path;
    EXPECT_FALSE(p.transport.empty());
  }
}

TEST(SerialClipSensor, MissingPortIsDisconnectedWithBackoff)
{
  base::VirtualClock clock;
  DeviceSpec spec;
  spec.driver = DriverKind::serial_clip_sensor;
  spec.serial_port = "/nonexistent/ttyACM7";
  SerialClipSensor sensor(spec, clock);
  auto s = sensor.poll();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::disconnected);
  EXPECT_EQ(s.error().device, "serial clip sensor /nonexistent/ttyACM7");
  EXPECT_EQ(sensor.connection(), ConnectionState::reconnecting);
  auto again = sensor.poll();
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().message.find("waiting to retry"), std::string::npos);
  auto h = sensor.clip_height_mm();
  ASSERT_FALSE(h.ok());
  EXPECT_EQ(h.error().code, ErrorCode::stale);
}

}  // namespace
}  // namespace thermoform::drivers
