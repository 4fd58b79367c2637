// GPIO logic through the GpioLines seam (no gpiochip here): active-low outputs, debounced inputs,
// failures and re-requesting the lines.
#include "thermoform/drivers/gpio.hpp"

#include <map>

#include <gtest/gtest.h>

namespace thermoform::drivers {
namespace {

using namespace std::chrono_literals;

struct FakeChip {
  std::map<int, bool> level;
  std::map<int, bool> is_output;
  bool fail_open = false;
  std::optional<int> fail_line;
  int opens = 0;
};

class FakeLines final : public GpioLines {
 public:
  explicit FakeLines(FakeChip& chip) : chip_(chip) {}
  Status request_output(int offset, bool level) override
  {
    if (auto e = fail(offset)) {
      return *e;
    }
    chip_.is_output[offset] = true;
    chip_.level[offset] = level;
    return {};
  }
  Status request_input(int offset) override
  {
    if (auto e = fail(offset)) {
      return *e;
    }
    chip_.is_output[offset] = false;
    return {};
  }
  Result<bool> get_level(int offset) override
  {
    if (auto e = fail(offset)) {
      return *e;
    }
    return chip_.level[offset];
  }
  Status set_level(int offset, bool level) override
  {
    if (auto e = fail(offset)) {
      return *e;
    }
    chip_.level[offset] = level;
    return {};
  }

 private:
  std::optional<Error> fail(int offset)
  {
    if (chip_.fail_line == offset) {
      return Error::make("gpio fake", "line " + std::to_string(offset), ErrorCode::io_error,
                         "Device or resource busy", 16);
    }
    return std::nullopt;
  }
  FakeChip& chip_;
};

GpioOpener fake_opener(FakeChip& chip)
{
  return [&chip](const DeviceSpec& spec) -> Result<std::unique_ptr<GpioLines>> {
    ++chip.opens;
    if (chip.fail_open) {
      return Error::make("gpio " + spec.chip, "", ErrorCode::io_error, "open: No such file or directory");
    }
    return std::unique_ptr<GpioLines>(std::make_unique<FakeLines>(chip));
  };
}

DeviceSpec gpio_spec()
{
  DeviceSpec spec;
  spec.driver = DriverKind::gpio;
  spec.chip = "gpiochip0";
  spec.debounce = 20ms;
  return spec;
}

TEST(Debouncer, ChangesOnlyAfterTheLevelHeldForTheDebounceTime)
{
  Debouncer d(20ms);
  base::TimePoint t{};
  EXPECT_FALSE(d.update(false, t));
  EXPECT_FALSE(d.update(true, t + 5ms));    // bounce
  EXPECT_FALSE(d.update(false, t + 10ms));  // back: pending cleared
  EXPECT_FALSE(d.update(true, t + 15ms));
  EXPECT_FALSE(d.update(true, t + 30ms));  // 15 ms held
  EXPECT_TRUE(d.update(true, t + 35ms));   // 20 ms held
  EXPECT_TRUE(d.update(false, t + 36ms));
  EXPECT_FALSE(d.update(false, t + 56ms));
}

TEST(GpioBank, ActiveLowOutputsStartOffAndSwitch)
{
  FakeChip chip;
  base::VirtualClock clock;
  GpioBank bank(gpio_spec(), clock, fake_opener(chip));
  bank.add_output(17, true, "heater");
  bank.add_output(27, false, "pump");
  ASSERT_TRUE(bank.refresh().ok());
  EXPECT_TRUE(chip.is_output[17]);
  EXPECT_TRUE(chip.level[17]);   // active-low relay: high = off
  EXPECT_FALSE(chip.level[27]);  // active-high: low = off
  EXPECT_FALSE(*bank.value(17));
  ASSERT_TRUE(bank.set(17, true).ok());
  ASSERT_TRUE(bank.set(27, true).ok());
  EXPECT_FALSE(chip.level[17]);
  EXPECT_TRUE(chip.level[27]);
  ASSERT_TRUE(bank.refresh().ok());
  EXPECT_TRUE(*bank.value(17));  // readback from the line
  EXPECT_TRUE(*bank.value(27));
  EXPECT_EQ(bank.connection(), ConnectionState::connected);
}

TEST(GpioBank, InputsAreDebouncedAndActiveLowInverted)
{
  FakeChip chip;
  base::VirtualClock clock;
  GpioBank bank(gpio_spec(), clock, fake_opener(chip));
  bank.add_input(22, true, "estop");  // the button pulls the line low when pressed
  chip.level[22] = true;
  ASSERT_TRUE(bank.refresh().ok());
  EXPECT_FALSE(*bank.value(22));
  chip.level[22] = false;  // pressed
  clock.advance(10ms);
  ASSERT_TRUE(bank.refresh().ok());
  EXPECT_FALSE(*bank.value(22));  // first seen low now
  clock.advance(10ms);
  ASSERT_TRUE(bank.refresh().ok());
  EXPECT_FALSE(*bank.value(22));  // low for 10 ms: not yet stable
  clock.advance(10ms);
  ASSERT_TRUE(bank.refresh().ok());
  EXPECT_TRUE(*bank.value(22));           // low for 20 ms
  EXPECT_FALSE(bank.set(22, true).ok());  // not an output
}

TEST(GpioBank, MissingChipIsDisconnectedAndRetriedWithBackoff)
{
  FakeChip chip;
  chip.fail_open = true;
  base::VirtualClock clock;
  GpioBank bank(gpio_spec(), clock, fake_opener(chip));
  bank.add_output(17, false, "heater");
  auto s = bank.refresh();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "gpio gpiochip0: open: No such file or directory");
  EXPECT_EQ(s.error().code, ErrorCode::disconnected);
  EXPECT_FALSE(bank.refresh().ok());
  EXPECT_EQ(chip.opens, 1);  // within the backoff: not retried
  chip.fail_open = false;
  clock.advance(100ms);
  EXPECT_TRUE(bank.refresh().ok());
  EXPECT_EQ(chip.opens, 2);
}

TEST(GpioBank, ALineFailureNamesTheLineAndReRequests)
{
  FakeChip chip;
  base::VirtualClock clock;
  GpioBank bank(gpio_spec(), clock, fake_opener(chip));
  bank.add_output(17, true, "heater");
  bank.add_input(23, false, "container_present");
  ASSERT_TRUE(bank.refresh().ok());
  ASSERT_TRUE(bank.set(17, true).ok());
  chip.fail_line = 23;
  auto s = bank.refresh();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "gpio gpiochip0: line 23 (container_present): Device or resource busy");
  EXPECT_EQ(bank.connection(), ConnectionState::reconnecting);
  chip.fail_line.reset();
  clock.advance(100ms);
  ASSERT_TRUE(bank.refresh().ok());
  EXPECT_EQ(chip.opens, 2);
  EXPECT_TRUE(chip.level[17]);  // re-requested: the output is off again (safe after a fault)
}

}  // namespace
}  // namespace thermoform::drivers
