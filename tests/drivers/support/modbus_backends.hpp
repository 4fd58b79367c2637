#pragma once

// Contract backends over real Modbus: a spawned thermoform-mockdev over TCP, or over a socat pty pair
// for RTU. Simulated time runs `time_scale` times faster than real time, so elapse() sleeps less.

#include <memory>

#include "thermoform/drivers/device_config.hpp"

#include "contract.hpp"
#include "process.hpp"

namespace thermoform::drivers::testing {

inline constexpr double hil_time_scale = 10.0;

class ModbusBackend final : public ContractBackend {
 public:
  /// `rtu` false: TCP. Extra mockdev arguments follow the defaults (--operator none, --time-scale).
  explicit ModbusBackend(bool rtu, std::vector<std::string> extra_args = {},
                         base::Duration watchdog = std::chrono::milliseconds(1000),
                         double time_scale = hil_time_scale);
  MachineIo& io() override { return *io_; }
  void elapse(base::Duration simulated) override;
  std::string control(const std::string& command) override { return mockdev_->control(command); }
  base::Duration watchdog_timeout() const override { return watchdog_; }
  Mockdev& mockdev() { return *mockdev_; }
  DeviceConfig& config() { return config_; }
  TempDir& dir() { return dir_; }

 private:
  TempDir dir_;
  std::unique_ptr<PtyPair> pty_;
  std::unique_ptr<Mockdev> mockdev_;
  base::SteadyClock clock_;
  DeviceConfig config_;
  base::Duration watchdog_;
  double time_scale_;
  std::unique_ptr<MachineIo> io_;
};

/// nullptr (with the reason printed) if the backend cannot run here.
std::unique_ptr<ContractBackend> make_modbus_backend(bool rtu);

}  // namespace thermoform::drivers::testing
