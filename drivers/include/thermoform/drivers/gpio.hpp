#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "thermoform/base/clock.hpp"
#include "thermoform/drivers/device_config.hpp"
#include "thermoform/drivers/machine_io.hpp"
#include "thermoform/drivers/result.hpp"

namespace thermoform::drivers {

/// The seam over libgpiod line requests: physical levels only (active-low is applied above it).
/// The real implementation uses the v1.6 C++ bindings; tests use a fake.
class GpioLines {
 public:
  virtual ~GpioLines() = default;
  /// Requests `offset` as an output driven to `level` at once.
  virtual Status request_output(int offset, bool level) = 0;
  /// Requests `offset` as an input.
  virtual Status request_input(int offset) = 0;
  /// The physical level of a requested line (for outputs: what the kernel drives).
  virtual Result<bool> get_level(int offset) = 0;
  /// Drives a requested output line.
  virtual Status set_level(int offset, bool level) = 0;
};

/// Opens the chip a gpio DeviceSpec names (e.g. "gpiochip0" or "/dev/gpiochip0").
using GpioOpener = std::function<Result<std::unique_ptr<GpioLines>>(const DeviceSpec& spec)>;

/// The libgpiod v1.6 opener. Fails with io_error naming the chip if it cannot be opened.
[[nodiscard]] Result<std::unique_ptr<GpioLines>> open_gpiod_lines(const DeviceSpec& spec);

/// Debounces one input sampled at each scan: the value changes only after the raw level has differed
/// from it for at least `stable_for` (the first sample is taken as is).
class Debouncer {
 public:
  explicit Debouncer(base::Duration stable_for) : stable_for_(stable_for) {}
  /// Feeds one raw sample taken at `now`; returns the debounced value.
  bool update(bool raw, base::TimePoint now);
  [[nodiscard]] bool value() const { return value_; }

 private:
  base::Duration stable_for_;
  bool initialized_ = false;
  bool value_ = false;
  bool pending_ = false;
  base::TimePoint pending_since_{};
};

/// The lines of one gpio device: outputs with active-high/low, debounced inputs. Requests the lines on
/// the first refresh (and again after a failure, with backoff). Outputs start off. Not thread-safe.
class GpioBank {
 public:
  /// `clock` must outlive the bank; `opener` defaults to open_gpiod_lines.
  GpioBank(const DeviceSpec& spec, const base::Clock& clock, GpioOpener opener = open_gpiod_lines);
  /// Declares a line before the first refresh. `label` names it in errors, e.g. "heater".
  void add_output(int offset, bool active_low, const std::string& label);
  void add_input(int offset, bool active_low, const std::string& label);
  /// Samples every input (debounced) and output readback; opens and requests lines if needed.
  Status refresh();
  /// The logical value of a line from the last refresh (true = signal on / switch active).
  [[nodiscard]] Result<bool> value(int offset) const;
  /// Switches an output (logical).
  Status set(int offset, bool on);
  [[nodiscard]] ConnectionState connection() const { return state_; }
  /// "gpio gpiochip0".
  [[nodiscard]] std::string describe() const { return "gpio " + spec_.chip; }

 private:
  struct Line {
    bool output = false;
    bool active_low = false;
    std::string label;
    Debouncer debouncer{base::Duration::zero()};
    std::optional<bool> logical;
  };
  Status ensure_open();
  Error line_error(int offset, const Error& e);
  [[nodiscard]] std::string line_label(int offset) const;

  DeviceSpec spec_;
  const base::Clock& clock_;
  GpioOpener opener_;
  std::unique_ptr<GpioLines> lines_;
  std::map<int, Line> bank_;
  ConnectionState state_ = ConnectionState::disconnected;
  base::TimePoint next_attempt_{};
  base::Duration backoff_;
};

/// open_machine with a custom GPIO opener (tests, or a board that needs special chip handling).
[[nodiscard]] std::unique_ptr<MachineIo> open_machine(const DeviceConfig& config, const base::Clock& clock,
                                                      const GpioOpener& gpio_opener);

}  // namespace thermoform::drivers
