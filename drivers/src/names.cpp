#include <fmt/format.h>

#include "thermoform/drivers/device_config.hpp"
#include "thermoform/drivers/machine_io.hpp"
#include "thermoform/drivers/result.hpp"
#include "thermoform/drivers/signals.hpp"
#include "thermoform/drivers/simulated_former.hpp"

namespace thermoform::drivers {

Error Error::make(std::string device, std::string address, ErrorCode code, const std::string& problem,
                  int detail_code)
{
  Error e;
  e.message = address.empty() ? fmt::format("{}: {}", device, problem)
                              : fmt::format("{}: {}: {}", device, address, problem);
  e.device = std::move(device);
  e.address = std::move(address);
  e.code = code;
  e.detail_code = detail_code;
  return e;
}

std::string_view signal_name(Signal signal) noexcept
{
  switch (signal) {
    case Signal::heater:
      return "heater";
    case Signal::pump:
      return "pump";
    case Signal::clip_height_mm:
      return "clip_height_mm";
    case Signal::container_present:
      return "container_present";
    case Signal::estop:
      return "estop";
    case Signal::sheet_temp_c:
      return "sheet_temp_c";
    case Signal::vacuum_kpa:
      return "vacuum_kpa";
  }
  return "unknown";
}

std::optional<Signal> signal_from_name(std::string_view name) noexcept
{
  for (Signal s : all_signals) {
    if (signal_name(s) == name) {
      return s;
    }
  }
  return std::nullopt;
}

const char* connection_state_name(ConnectionState state) noexcept
{
  switch (state) {
    case ConnectionState::connected:
      return "connected";
    case ConnectionState::reconnecting:
      return "reconnecting";
    case ConnectionState::disconnected:
      return "disconnected";
  }
  return "unknown";
}

const char* driver_kind_name(DriverKind kind) noexcept
{
  switch (kind) {
    case DriverKind::mock:
      return "mock";
    case DriverKind::modbus_tcp:
      return "modbus_tcp";
    case DriverKind::modbus_rtu:
      return "modbus_rtu";
    case DriverKind::gpio:
      return "gpio";
    case DriverKind::serial_clip_sensor:
      return "serial_clip_sensor";
  }
  return "unknown";
}

const char* operator_action_name(OperatorAction action) noexcept
{
  switch (action) {
    case OperatorAction::prepare_heating:
      return "prepare_heating";
    case OperatorAction::raise_clip_load_container_lower_clip:
      return "raise_clip_load_container_lower_clip";
    case OperatorAction::remove_part:
      return "remove_part";
  }
  return "unknown";
}

std::optional<OperatorAction> operator_action_from_name(const std::string& name) noexcept
{
  for (auto a : {OperatorAction::prepare_heating, OperatorAction::raise_clip_load_container_lower_clip,
                 OperatorAction::remove_part}) {
    if (name == operator_action_name(a)) {
      return a;
    }
  }
  return std::nullopt;
}

}  // namespace thermoform::drivers
