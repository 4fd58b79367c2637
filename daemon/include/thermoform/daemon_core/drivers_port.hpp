#pragma once
// The sequencer's MachinePort over the hardware layer (thermoform::drivers::MachineIo).

#include <memory>

#include "thermoform/daemon_core/forming.hpp"
#include "thermoform/daemon_core/machine_port.hpp"
#include "thermoform/drivers/machine_io.hpp"
#include "thermoform/drivers/mock.hpp"

namespace thermoform::daemon_core {

class DriversMachinePort final : public MachinePort {
 public:
  /// Takes ownership of `io`. A drivers::MockMachine counts as simulated.
  explicit DriversMachinePort(std::unique_ptr<drivers::MachineIo> io);

  MachineInputs scan() override;
  void set_heater(bool on) override;
  void set_pump(bool on) override;
  /// Unsupported on devices without timed outputs (GPIO): the host-side supervisor is the limit there.
  void arm_heater_pulse_limit(std::chrono::milliseconds limit) override;
  void all_off() noexcept override;
  void clear_device_faults() override;
  void set_scan_interrupt(const std::atomic<bool>* flag) override { io_->set_scan_interrupt(flag); }
  [[nodiscard]] std::string describe() const override { return io_->describe(); }
  [[nodiscard]] bool is_simulated() const override { return mock_ != nullptr; }

  /// The clip positions from the device config, with `moved_tolerance_mm` from the daemon's.
  [[nodiscard]] ClipLimits clip_limits(double moved_tolerance_mm) const;
  /// The mock machine, or nullptr on real hardware.
  [[nodiscard]] drivers::MockMachine* mock() const noexcept { return mock_; }
  [[nodiscard]] drivers::MachineIo& io() noexcept { return *io_; }

 private:
  std::unique_ptr<drivers::MachineIo> io_;
  drivers::MockMachine* mock_ = nullptr;
};

}  // namespace thermoform::daemon_core
