#pragma once

#include <array>
#include <atomic>
#include <memory>
#include <optional>
#include <string>

#include "thermoform/base/clock.hpp"
#include "thermoform/base/enum_names.hpp"
#include "thermoform/drivers/result.hpp"
#include "thermoform/drivers/signals.hpp"

namespace thermoform::drivers {

struct DeviceConfig;

/// How the HAL currently reaches its devices (the worst over all devices of the machine).
enum class ConnectionState {
  connected,     ///< the last request to every device succeeded
  reconnecting,  ///< a device was lost; the next call after the backoff retries the connection
  disconnected,  ///< never connected yet, or closed
};

/// The names of the connection states, e.g. "reconnecting" (base::name_of).
constexpr std::array<base::EnumName<ConnectionState>, 3> enum_names(ConnectionState)
{
  using enum ConnectionState;
  return {{{connected, "connected"}, {reconnecting, "reconnecting"}, {disconnected, "disconnected"}}};
}

/// Every input of the machine read in one scan, plus the output readback and the device-side safety
/// state. Absent optional signals are nullopt.
struct InputSnapshot {
  base::TimePoint at{};                ///< when the scan completed, on the injected clock
  double clip_height_mm = 0.0;         ///< see ClipGeometry: 0 = clip down at its lower stop
  bool container_present = false;      ///< the model container is in the machine
  bool estop_pressed = false;          ///< the e-stop is pressed
  std::optional<double> sheet_temp_c;  ///< nullopt: not bound, or the device reports "no sensor"
  std::optional<double> vacuum_kpa;    ///< nullopt: not bound
  bool heater_on = false;              ///< heater relay state as the device reports it (readback)
  bool pump_on = false;                ///< pump relay state as the device reports it (readback)
  double heater_pulse_seconds = 0.0;   ///< on-time of the current heater pulse (0 when off)
  bool watchdog_tripped = false;       ///< latched: the device cut the outputs because the host fell silent
  bool pulse_limit_reached = false;    ///< latched: the device cut the heater at the armed pulse limit
};

/// The hardware abstraction the daemon drives the vacuum former through: a scan-based interface
/// (LinuxCNC HAL / Klipper style). The daemon calls scan() periodically (e.g. at 50 Hz); each scan
/// reads every input and refreshes the device's communication watchdog. Outputs are written at once
/// by set_heater()/set_pump(). Every call can fail and returns the failure as a value naming device and
/// address; a failed call never leaves a silent default. After a connection loss, calls fail fast
/// with ErrorCode::disconnected until the reconnect backoff has passed, then retry the connection
/// (exponential backoff between the configured minimum and maximum).
///
/// Latched device safety (Modbus devices and the mock): when the watchdog trips or the pulse limit is
/// reached, the device switches the affected outputs off and refuses to switch them on again (the
/// write fails with ErrorCode::device_exception) until clear_latched_faults(). The e-stop likewise
/// forces both outputs off while pressed.
///
/// Not thread-safe: one thread (the daemon's scan loop) owns an instance.
class MachineIo {
 public:
  virtual ~MachineIo() = default;

  /// Reads all inputs and output readbacks; refreshes the device watchdog. Fails if any device fails
  /// (the error names the first failing device and address), or with ErrorCode::device_exception if an
  /// output reads back on while commanded off (stuck relay).
  virtual Result<InputSnapshot> scan() = 0;
  /// Switches the heater relay. Fails e.g. while the e-stop is pressed or a safety latch is set.
  virtual Status set_heater(bool on) = 0;
  /// Switches the vacuum pump relay.
  virtual Status set_pump(bool on) = 0;
  /// Arms the device-side heater pulse limit: the device itself turns the heater off once the current
  /// pulse has lasted `limit` (resolution 0.1 s on Modbus), even if the host crashed. Zero disarms.
  /// ErrorCode::unsupported if the heater's device has no timed output; invalid_argument if negative.
  virtual Status arm_heater_pulse_limit(base::Duration limit) = 0;
  /// Clears the latched watchdog and pulse-limit flags so the outputs may be switched on again.
  virtual Status clear_latched_faults() = 0;
  /// The safe state: every output off, trying every channel even if one fails; returns the first error.
  virtual Status all_off() = 0;
  /// The current connection state (no I/O).
  [[nodiscard]] virtual ConnectionState connection() const = 0;
  /// One line naming the machine and its devices, e.g. "bench former: modbus tcp 127.0.0.1:1502 unit 1".
  [[nodiscard]] virtual std::string describe() const = 0;
  /// True if the machine's config binds `signal`.
  [[nodiscard]] virtual bool has(Signal signal) const = 0;
  /// True if the heater's device enforces the communication watchdog and the pulse limit itself
  /// (Modbus and mock); false for GPIO, where only the host-side limit in scan() applies.
  [[nodiscard]] virtual bool has_device_safety() const = 0;
  /// Clip geometry of this machine (from the config).
  [[nodiscard]] virtual ClipGeometry clip_geometry() const = 0;
  /// While `*flag` is true (checked before every bus transaction of a scan but the first), scan() gives
  /// up with ErrorCode::interrupted: the caller has something more urgent for the bus (the e-stop), so
  /// it waits for at most one transaction. Nothing is latched or closed; the next scan reads everything.
  /// nullptr turns it off; the flag must outlive its use. Devices without a bus ignore it.
  virtual void set_scan_interrupt(const std::atomic<bool>* flag) { (void)flag; }
};

/// Opens the machine a validated config describes, connecting lazily: the first scan() connects.
/// `clock` must outlive the result. For a "mock" device the returned object is a MockMachine
/// (thermoform/drivers/mock.hpp). Throws base::JsonError only for things load_device_config cannot check
/// (e.g. a mock device combined with a second device).
[[nodiscard]] std::unique_ptr<MachineIo> open_machine(const DeviceConfig& config, const base::Clock& clock);

}  // namespace thermoform::drivers
