#include "thermoform/daemon_core/drivers_port.hpp"

#include <stdexcept>

namespace thermoform::daemon_core {

DriversMachinePort::DriversMachinePort(std::unique_ptr<drivers::MachineIo> io)
    : io_(std::move(io)), mock_(dynamic_cast<drivers::MockMachine*>(io_.get()))
{
}

MachineInputs DriversMachinePort::scan()
{
  MachineInputs in;
  auto snapshot = io_->scan();
  if (!snapshot) {
    in.connected = false;
    in.interrupted = snapshot.error().code == drivers::ErrorCode::interrupted;
    in.error = snapshot.error().message;
    return in;
  }
  in.connected = true;
  in.clip_height_mm = snapshot->clip_height_mm;
  in.container_present = snapshot->container_present;
  in.estop_pressed = snapshot->estop_pressed;
  in.heater_on = snapshot->heater_on;
  in.pump_on = snapshot->pump_on;
  in.sheet_temperature_c = snapshot->sheet_temp_c;
  if (snapshot->watchdog_tripped) {
    in.device_fault = "the device's watchdog cut the outputs (the host fell silent)";
  } else if (snapshot->pulse_limit_reached) {
    in.device_fault = "the device's heater pulse limit cut the heater";
  }
  return in;
}

void DriversMachinePort::set_heater(bool on)
{
  if (auto status = io_->set_heater(on); !status) {
    throw std::runtime_error(status.error().message);
  }
}

void DriversMachinePort::set_pump(bool on)
{
  if (auto status = io_->set_pump(on); !status) {
    throw std::runtime_error(status.error().message);
  }
}

void DriversMachinePort::arm_heater_pulse_limit(std::chrono::milliseconds limit)
{
  auto status = io_->arm_heater_pulse_limit(limit);
  if (!status && status.error().code != drivers::ErrorCode::unsupported) {
    throw std::runtime_error(status.error().message);
  }
}

void DriversMachinePort::all_off() noexcept
{
  try {
    (void)io_->all_off();
  } catch (...) {
    // all_off is the last resort: nothing to do but keep going.
  }
}

void DriversMachinePort::clear_device_faults()
{
  if (auto status = io_->clear_latched_faults(); !status) {
    throw std::runtime_error(status.error().message);
  }
}

ClipLimits DriversMachinePort::clip_limits(double moved_tolerance_mm) const
{
  const auto geometry = io_->clip_geometry();
  return ClipLimits{geometry.down_max_mm, geometry.raised_min_mm, moved_tolerance_mm};
}

}  // namespace thermoform::daemon_core
