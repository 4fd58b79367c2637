#include "thermoform/drivers/device_config.hpp"

#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

namespace thermoform::drivers {
namespace {

const std::string config_dir = THERMOFORM_SOURCE_DIR "/config/devices/";

TEST(DeviceConfig, ShippedConfigsLoad)
{
  for (const char* name :
       {"mock.json", "modbus-tcp.json", "modbus-rtu.json", "gpio.json", "modbus-tcp-serial-clip.json"}) {
    SCOPED_TRACE(name);
    DeviceConfig c = load_device_config(config_dir + name);
    EXPECT_FALSE(c.name.empty());
    for (Signal s : all_signals) {
      if (is_required(s)) {
        EXPECT_NE(c.binding(s), nullptr) << base::name_of(s);
      }
    }
  }
}

TEST(DeviceConfig, ModbusTcpConfigIsTheDefaultRegisterMap)
{
  DeviceConfig c = load_device_config(config_dir + "modbus-tcp.json");
  ASSERT_EQ(c.devices.size(), 1U);
  EXPECT_EQ(c.devices[0].driver, DriverKind::modbus_tcp);
  EXPECT_EQ(c.devices[0].unit_id, 1);
  auto expect = [&](Signal s, BindingKind kind, int address) {
    const SignalBinding* b = c.binding(s);
    ASSERT_NE(b, nullptr);
    EXPECT_EQ(b->kind, kind) << base::name_of(s);
    EXPECT_EQ(b->address, address) << base::name_of(s);
  };
  expect(Signal::heater, BindingKind::coil, 0);
  expect(Signal::pump, BindingKind::coil, 1);
  expect(Signal::estop, BindingKind::discrete_input, 0);
  expect(Signal::container_present, BindingKind::discrete_input, 1);
  expect(Signal::clip_height_mm, BindingKind::input_register, 0);
  expect(Signal::sheet_temp_c, BindingKind::input_register, 3);
  EXPECT_DOUBLE_EQ(c.binding(Signal::clip_height_mm)->scale, 0.1);
  EXPECT_EQ(c.binding(Signal::sheet_temp_c)->absent_value, 0x8000);
  EXPECT_EQ(c.binding(Signal::vacuum_kpa), nullptr);  // absent, not faked
}

/// The shipped TCP config with one edit applied by `edit`; returns the error message or "".
std::string error_of(const std::function<void(nlohmann::json&)>& edit)
{
  std::ifstream in(config_dir + "modbus-tcp.json");
  nlohmann::json j = nlohmann::json::parse(in);
  edit(j);
  try {
    (void)parse_device_config(j.dump(), "x.json");
  } catch (const base::JsonError& e) {
    return e.what();
  }
  return "";
}

TEST(DeviceConfig, RejectsWithOneLineNamingFileAndField)
{
  struct Case {
    std::function<void(nlohmann::json&)> edit;
    std::string expected;
  };
  std::vector<Case> cases = {
      {[](auto& j) { j["devices"]["io"]["colour"] = "red"; }, "x.json: devices.io.colour: unknown key"},
      {[](auto& j) { j["bogus"] = 1; }, "x.json: bogus: unknown key"},
      {[](auto& j) { j["signals"]["heater"]["coil"] = -1; },
       "x.json: signals.heater.coil: -1 is not a Modbus address (outside [0, 65535])"},
      {[](auto& j) { j["signals"]["heater"]["coil"] = 70000; },
       "signals.heater.coil: 70000 is not a Modbus address"},
      {[](auto& j) { j["signals"]["pump"]["coil"] = 0; },
       "x.json: signals.pump: register-map address 0 on device \"io\" is already bound to heater"},
      {[](auto& j) { j["signals"]["heater"].erase("device"); },
       "x.json: signals.heater.device: is required (an output without a device)"},
      {[](auto& j) { j["signals"]["pump"]["device"] = "relay"; },
       "x.json: signals.pump.device: no device \"relay\" in devices"},
      {[](auto& j) { j["signals"].erase("estop"); }, "x.json: signals: estop is required but not bound"},
      {[](auto& j) { j["signals"]["flux"] = nlohmann::json::object(); },
       "x.json: signals.flux: unknown signal"},
      {[](auto& j) { j["devices"]["io"]["port"] = 0; }, "x.json: devices.io.port: 0 is not a TCP port"},
      {[](auto& j) { j["devices"]["io"]["unit_id"] = 300; },
       "devices.io.unit_id: 300 is not a Modbus unit id"},
      {[](auto& j) { j["devices"]["io"]["driver"] = "canbus"; },
       "devices.io.driver: unknown driver \"canbus\""},
      {[](auto& j) { j["signals"]["heater"].erase("coil"); },
       "signals.heater.coil: is required for a modbus_tcp device"},
      {[](auto& j) { j["signals"]["heater"]["discrete_input"] = 3; },
       "signals.heater.discrete_input: unknown key"},
      {[](auto& j) { j["devices"]["io"]["response_timeout_ms"] = "fast"; },
       "devices.io.response_timeout_ms: expected an integer, got string"},
  };
  for (const auto& c : cases) {
    std::string msg = error_of(c.edit);
    EXPECT_NE(msg.find(c.expected), std::string::npos) << "got: " << msg << "\nwanted: " << c.expected;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

TEST(DeviceConfig, RejectsASignalBoundTwiceAsDuplicateKey)
{
  std::string text = R"({"devices": {"io": {"driver": "modbus_tcp", "host": "h"}},
    "signals": {"heater": {"device": "io", "coil": 0}, "heater": {"device": "io", "coil": 5}}})";
  try {
    (void)parse_device_config(text, "dup.json");
    FAIL() << "accepted a duplicate signal";
  } catch (const base::JsonError& e) {
    EXPECT_STREQ(e.what(), "dup.json: signals.heater: appears twice (a signal bound twice)");
  }
}

TEST(DeviceConfig, RejectsBadJsonAndMissingFiles)
{
  EXPECT_THROW((void)parse_device_config("{\"devices\": ", "broken.json"), base::JsonError);
  try {
    (void)load_device_config("/nonexistent/dev.json");
    FAIL();
  } catch (const base::JsonError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/dev.json: no such file");
  }
}

TEST(DeviceConfig, GpioRejectsAnalogSignalsAndSerialOnlyServesTheClip)
{
  std::string analog = R"({"devices": {"g": {"driver": "gpio"}},
    "signals": {"clip_height_mm": {"device": "g", "line": 3}}})";
  EXPECT_THROW((void)parse_device_config(analog, "g.json"), base::JsonError);
  std::string serial =
      R"({"devices": {"g": {"driver": "gpio"}, "s": {"driver": "serial_clip_sensor", "serial_port": "/dev/x"}},
    "signals": {"heater": {"device": "s"}}})";
  try {
    (void)parse_device_config(serial, "s.json");
    FAIL();
  } catch (const base::JsonError& e) {
    EXPECT_NE(std::string(e.what()).find("can only serve clip_height_mm"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace thermoform::drivers
