#include <fmt/format.h>

#include "device.hpp"

namespace thermoform::drivers::detail {

std::unique_ptr<Device> make_gpio_device(const DeviceSpec& spec, const Clock& /*clock*/)
{
  throw ConfigError(fmt::format("devices.{}: driver gpio is not built yet", spec.name));
}

std::unique_ptr<Device> make_serial_clip_device(const DeviceSpec& spec, const Clock& /*clock*/)
{
  throw ConfigError(fmt::format("devices.{}: driver serial_clip_sensor is not built yet", spec.name));
}

}  // namespace thermoform::drivers::detail
