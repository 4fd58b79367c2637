// GPIO against a real kernel chip from gpio-sim (configfs bank with at least 2 lines). Skipped where
// there is none, as on the build machine (no gpio-sim module, no /dev/gpiochip*).
#include <filesystem>
#include <fstream>
#include <gpiod.hpp>
#include <thread>

#include <gtest/gtest.h>

#include "thermoform/drivers/gpio.hpp"

namespace thermoform::drivers {
namespace {

using namespace std::chrono_literals;

/// The first gpio-sim chip with >= 2 lines: its name (gpiochipN).
std::optional<std::string> find_gpio_sim_chip()
{
  if (!std::filesystem::exists("/dev")) {
    return std::nullopt;
  }
  for (const auto& entry : std::filesystem::directory_iterator("/dev")) {
    std::string name = entry.path().filename().string();
    if (name.rfind("gpiochip", 0) != 0) {
      continue;
    }
    try {
      gpiod::chip chip(entry.path().string());
      if (chip.label().rfind("gpio-sim", 0) == 0 && chip.num_lines() >= 2) {
        return name;
      }
    } catch (const std::exception&) {
    }
  }
  return std::nullopt;
}

std::filesystem::path sim_attr(const std::string& chip, int line, const char* attr)
{
  return std::filesystem::path("/sys/bus/gpio/devices") / chip / ("sim_gpio" + std::to_string(line)) / attr;
}

std::string read_attr(const std::filesystem::path& p)
{
  std::ifstream in(p);
  std::string s;
  in >> s;
  return s;
}

TEST(GpioSim, OutputsDriveAndInputsFollowTheSimulatedPull)
{
  auto chip = find_gpio_sim_chip();
  if (!chip) {
    GTEST_SKIP()
        << "no /dev/gpiochip* from gpio-sim here (needs the gpio-sim kernel module and a configfs bank "
           "with 2+ lines, as root)";
  }
  base::VirtualClock clock;
  DeviceSpec spec;
  spec.driver = DriverKind::gpio;
  spec.chip = *chip;
  spec.debounce = 20ms;
  GpioBank bank(spec, clock);
  bank.add_output(0, true, "heater");
  bank.add_input(1, false, "container_present");
  auto s = bank.refresh();
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(read_attr(sim_attr(*chip, 0, "value")), "1");  // active-low, off
  ASSERT_TRUE(bank.set(0, true).ok());
  EXPECT_EQ(read_attr(sim_attr(*chip, 0, "value")), "0");
  std::ofstream(sim_attr(*chip, 1, "pull")) << "pull-up";
  std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(bank.refresh().ok());
  clock.advance(25ms);
  ASSERT_TRUE(bank.refresh().ok());
  EXPECT_TRUE(*bank.value(1));
  std::ofstream(sim_attr(*chip, 1, "pull")) << "pull-down";
  std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(bank.refresh().ok());
  clock.advance(25ms);
  ASSERT_TRUE(bank.refresh().ok());
  EXPECT_FALSE(*bank.value(1));
}

TEST(GpioChip, AMissingChipIsAClearError)
{
  DeviceSpec spec;
  spec.driver = DriverKind::gpio;
  spec.chip = "gpiochip-that-does-not-exist";
  auto r = open_gpiod_lines(spec);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message.rfind("gpio gpiochip-that-does-not-exist: open: ", 0), 0U) << r.error().message;
}

}  // namespace
}  // namespace thermoform::drivers
