#pragma once
// The sequencer's narrow view of the machine: named inputs read once per scan, two outputs,
// and a clock. drivers_machine.hpp adapts thermoform::drivers::MachineIo to it.

#include <chrono>
#include <string>

namespace thermoform::daemon_core {

/// Time as the sequencer sees it. Steady (never jumps); virtual in tests, scaled on mock backends.
class Clock {
 public:
  using duration = std::chrono::nanoseconds;
  using time_point = std::chrono::time_point<std::chrono::steady_clock, duration>;
  virtual ~Clock() = default;
  /// Current time on this clock.
  [[nodiscard]] virtual time_point now() const = 0;
  /// How many clock seconds pass per real second (1 on a real machine).
  [[nodiscard]] virtual double scale() const { return 1.0; }
};

/// The real steady clock, optionally accelerated by `scale` (mock backends only).
class ScaledSteadyClock final : public Clock {
 public:
  explicit ScaledSteadyClock(double scale = 1.0);
  [[nodiscard]] time_point now() const override;
  [[nodiscard]] double scale() const override { return scale_; }

 private:
  double scale_;
  std::chrono::steady_clock::time_point origin_;
};

/// A clock tests move by hand.
class ManualClock final : public Clock {
 public:
  [[nodiscard]] time_point now() const override { return now_; }
  /// Moves time forward by `step` (>= 0).
  void advance(duration step) { now_ += step; }

 private:
  time_point now_{};
};

/// One scan of the machine's inputs.
struct MachineInputs {
  bool connected = false;          ///< false: the device did not answer this scan
  double clip_height_mm = 0.0;     ///< sheet clip height above the bed
  bool container_present = false;  ///< model container on the bed
  bool estop_pressed = false;
  bool heater_on = false;  ///< readback of the heater output
  bool pump_on = false;    ///< readback of the pump output
  std::string error;       ///< why the scan failed, when !connected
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
  /// One line naming the backend ("mock", "modbus-tcp 127.0.0.1:1502").
  [[nodiscard]] virtual std::string describe() const = 0;
  /// True for simulated backends: only they may run on an accelerated clock.
  [[nodiscard]] virtual bool is_simulated() const = 0;
};

}  // namespace thermoform::daemon_core
