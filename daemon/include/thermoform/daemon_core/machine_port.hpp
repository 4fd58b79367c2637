#pragma once
// The sequencer's narrow view of the machine: named inputs read once per scan, two outputs,
// and a clock (base::Clock, shared with the drivers so the mock backend runs on the sequencer's
// time line). drivers_port.hpp adapts thermoform::drivers::MachineIo to it.

#include <atomic>
#include <chrono>
#include <optional>
#include <string>

namespace thermoform::daemon_core {

/// One scan of the machine's inputs.
struct MachineInputs {
  bool connected = false;          ///< false: the device did not answer this scan
  double clip_height_mm = 0.0;     ///< sheet clip height above the bed
  bool container_present = false;  ///< model container on the bed
  bool estop_pressed = false;
  bool heater_on = false;  ///< readback of the heater output
  bool pump_on = false;    ///< readback of the pump output
  /// The sheet temperature in degrees C; nullopt when the device has no such input or reports "no sensor".
  std::optional<double> sheet_temperature_c;
  std::string error;         ///< why the scan failed, when !connected
  std::string device_fault;  ///< a latched device-side cut (watchdog, pulse limit), "" if none
  bool interrupted = false;  ///< the scan was given up for the e-stop behind it: no reading at all
};

/// The outputs and the device-side heater cut-off. Implementations throw std::runtime_error when
/// the device cannot be reached; all_off must not throw.
class MachinePort {
 public:
  virtual ~MachinePort() = default;
  /// Reads all inputs at once. Never throws: a lost device gives connected == false.
  [[nodiscard]] virtual MachineInputs scan() = 0;
  /// Switches the heater (throws on a device error).
  virtual void set_heater(bool on) = 0;
  /// Switches the vacuum pump (throws on a device error).
  virtual void set_pump(bool on) = 0;
  /// Arms the device's own heater limit: it drops the heater after `limit` whatever the host does.
  virtual void arm_heater_pulse_limit(std::chrono::milliseconds limit) = 0;
  /// Heater and pump off, best effort, never throws.
  virtual void all_off() noexcept = 0;
  /// Clears the device's latched cut-offs (watchdog, pulse limit) on reset. Throws on a device error.
  virtual void clear_device_faults() {}
  /// While `*flag` is true, scan() may give up between two bus transactions and return
  /// `interrupted` (drivers::MachineIo::set_scan_interrupt). nullptr: off.
  virtual void set_scan_interrupt(const std::atomic<bool>* flag) { (void)flag; }
  /// One line naming the backend ("mock", "modbus-tcp 127.0.0.1:1502").
  [[nodiscard]] virtual std::string describe() const = 0;
  /// True for simulated backends: only they may run on an accelerated clock.
  [[nodiscard]] virtual bool is_simulated() const = 0;
};

}  // namespace thermoform::daemon_core
