#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "thermoform/base/clock.hpp"
#include "thermoform/base/enum_names.hpp"
#include "thermoform/base/strict_json.hpp"
#include "thermoform/drivers/signals.hpp"
#include "thermoform/drivers/simulated_former.hpp"

namespace thermoform::drivers {

/// Which driver talks to a device.
enum class DriverKind { mock, modbus_tcp, modbus_rtu, gpio, serial_clip_sensor };

/// The config names of the drivers, e.g. "modbus_tcp" (base::name_of, base::from_name).
constexpr std::array<base::EnumName<DriverKind>, 5> enum_names(DriverKind)
{
  using enum DriverKind;
  return {{{mock, "mock"},
           {modbus_tcp, "modbus_tcp"},
           {modbus_rtu, "modbus_rtu"},
           {gpio, "gpio"},
           {serial_clip_sensor, "serial_clip_sensor"}}};
}

/// One entry of "devices". Fields not used by the driver keep their defaults.
struct DeviceSpec {
  std::string name;  ///< the key in "devices", referenced by signal bindings
  DriverKind driver = DriverKind::mock;
  // modbus_tcp
  std::string host = "127.0.0.1";
  int port = 502;
  // modbus_rtu, serial_clip_sensor
  std::string serial_port;
  int baud = 19200;
  char parity = 'N';  ///< 'N', 'E' or 'O'
  int data_bits = 8;
  int stop_bits = 1;
  // modbus_*
  int unit_id = 1;
  base::Duration response_timeout = std::chrono::milliseconds(200);
  base::Duration watchdog_timeout =
      std::chrono::milliseconds(1000);  ///< written to holding 0 on connect; 0 = off
  // every networked driver
  base::Duration reconnect_min = std::chrono::milliseconds(100);
  base::Duration reconnect_max = std::chrono::milliseconds(5000);
  // gpio
  std::string chip = "gpiochip0";
  base::Duration debounce = std::chrono::milliseconds(20);
  // serial_clip_sensor: a reading older than this is an error
  base::Duration stale_after = std::chrono::milliseconds(500);
  // mock
  FormerParams former;
  OperatorBehaviour operator_behaviour;
};

/// Where a signal lives on its device.
enum class BindingKind { coil, discrete_input, input_register, gpio_line, serial_value };

/// One entry of "signals": `signal` is read from / written to `device` at `address`.
struct SignalBinding {
  Signal signal = Signal::heater;
  std::string device;  ///< a DeviceSpec::name
  BindingKind kind = BindingKind::coil;
  int address = 0;          ///< coil/discrete input/register number, or GPIO line offset; 0 for serial
  bool active_low = false;  ///< gpio_line: the line is low when the signal is true
  double scale = 1.0;       ///< input_register: value = raw * scale + offset
  double offset = 0.0;
  bool is_signed = false;           ///< input_register: raw is int16
  std::optional<int> absent_value;  ///< input_register: this raw value means "no sensor" (e.g. 32768)
};

/// A validated machine description: its devices and the binding of every signal.
struct DeviceConfig {
  std::string source;  ///< the file it came from (or "<string>"), for messages
  std::string name;    ///< human name of the machine
  std::vector<DeviceSpec> devices;
  std::vector<SignalBinding> signals;
  ClipGeometry clip;

  /// The binding of `signal`, or nullptr if the machine lacks it.
  [[nodiscard]] const SignalBinding* binding(Signal signal) const;
  /// The device called `name`, or nullptr.
  [[nodiscard]] const DeviceSpec* device(const std::string& name) const;
};

/// Loads and validates a device config file (format: docs/drivers.md). Rejects unknown keys, bad
/// addresses, a signal bound twice, a binding to an unknown device, a missing required signal, and a
/// binding kind the device's driver cannot serve. Throws base::JsonError, one line naming the file and
/// the field: "config/devices/x.json: signals.heater.coil: -1 is not a Modbus address (outside [0, 65535])".
[[nodiscard]] DeviceConfig load_device_config(const std::filesystem::path& path);
/// The same from JSON text; `source` names it in messages.
[[nodiscard]] DeviceConfig parse_device_config(const std::string& json_text, const std::string& source);

}  // namespace thermoform::drivers
