#pragma once

// Internal: one physical device of a machine (a Modbus module, a GPIO chip, a serial sensor). The
// BoundMachine maps named signals onto devices; devices know addresses, not signal meanings (except the
// heater binding for safety features).

#include <optional>
#include <string>

#include "thermoform/base/clock.hpp"
#include "thermoform/drivers/device_config.hpp"
#include "thermoform/drivers/machine_io.hpp"
#include "thermoform/drivers/result.hpp"

namespace thermoform::drivers::detail {

/// The device-side safety state read during the last refresh.
struct DeviceSafety {
  double heater_pulse_seconds = 0;
  bool watchdog_tripped = false;
  bool pulse_limit_reached = false;
};

/// A human label for a binding's address, e.g. "coil 0 (heater)".
std::string address_label(const SignalBinding& binding);

class Device {
 public:
  virtual ~Device() = default;
  [[nodiscard]] virtual std::string describe() const = 0;
  /// Registers a binding before the first refresh (what to read each scan).
  virtual void bind(const SignalBinding& binding) = 0;
  /// One scan: reads every bound input and readback, refreshes the device watchdog.
  virtual Status refresh() = 0;
  /// The value of a bound input or output readback from the last refresh (bits as 0/1); nullopt
  /// if the device reports "no sensor".
  [[nodiscard]] virtual Result<std::optional<double>> value(const SignalBinding& binding) const = 0;
  virtual Status write(const SignalBinding& binding, bool on) = 0;
  /// nullopt if the device has no safety features (then the host tracks the pulse itself).
  [[nodiscard]] virtual std::optional<DeviceSafety> safety() const { return std::nullopt; }
  virtual Status arm_pulse_limit(base::Duration limit)
  {
    (void)limit;
    return Error::make(describe(), "", ErrorCode::unsupported, "no device-side heater pulse limit");
  }
  virtual Status clear_latches() { return {}; }
  /// MachineIo::set_scan_interrupt for this device's refresh(); only devices with several
  /// transactions per refresh need it.
  virtual void set_scan_interrupt(const std::atomic<bool>* flag) { (void)flag; }
  [[nodiscard]] virtual ConnectionState connection() const = 0;
};

}  // namespace thermoform::drivers::detail
