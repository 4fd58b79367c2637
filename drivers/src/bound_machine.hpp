#pragma once

// Internal: the MachineIo that maps named signals onto devices per the config.

#include <map>
#include <memory>

#include "device.hpp"

namespace thermoform::drivers::detail {

class BoundMachine final : public MachineIo {
 public:
  BoundMachine(const DeviceConfig& config, std::map<std::string, std::unique_ptr<Device>> devices,
               const base::Clock& clock);
  Result<InputSnapshot> scan() override;
  Status set_heater(bool on) override { return set_output(Signal::heater, on); }
  Status set_pump(bool on) override { return set_output(Signal::pump, on); }
  Status arm_heater_pulse_limit(base::Duration limit) override;
  Status clear_latched_faults() override;
  Status all_off() override;
  [[nodiscard]] ConnectionState connection() const override;
  [[nodiscard]] std::string describe() const override;
  [[nodiscard]] bool has(Signal signal) const override { return config_.binding(signal) != nullptr; }
  [[nodiscard]] bool has_device_safety() const override;
  [[nodiscard]] ClipGeometry clip_geometry() const override { return config_.clip; }
  void set_scan_interrupt(const std::atomic<bool>* flag) override;
  Device& device(const std::string& name) { return *devices_.at(name); }

 private:
  Status set_output(Signal signal, bool on);
  Result<std::optional<double>> read(Signal signal) const;
  Device& device_of(Signal signal) const { return *devices_.at(config_.binding(signal)->device); }

  DeviceConfig config_;
  std::map<std::string, std::unique_ptr<Device>> devices_;
  const base::Clock& clock_;
  bool heater_commanded_ = false, pump_commanded_ = false;
  // Host-side pulse limit, for heater devices without one of their own (GPIO).
  base::TimePoint pulse_start_{};
  std::optional<base::Duration> host_pulse_limit_;
  bool host_pulse_limit_reached_ = false;
  InputSnapshot last_{};
  const std::atomic<bool>* interrupt_ = nullptr;
};

}  // namespace thermoform::drivers::detail
