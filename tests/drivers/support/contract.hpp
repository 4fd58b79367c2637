#pragma once

// The one contract suite every MachineIo backend must pass (mock, Modbus TCP and RTU against mockdev).
// A backend provides the machine, a way to let simulated time pass, and the mockdev control language
// to drive the simulated world (operator prompts, faults).

#include <functional>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/drivers/machine_io.hpp"

namespace thermoform::drivers::testing {

class ContractBackend {
 public:
  virtual ~ContractBackend() = default;
  virtual MachineIo& io() = 0;
  /// Lets `simulated` machine time pass without touching the machine (virtual clock or sleep).
  virtual void elapse(base::Duration simulated) = 0;
  /// One command of the control language (docs/drivers.md); returns the reply line.
  virtual std::string control(const std::string& command) = 0;
  /// The device watchdog timeout the backend's config writes (simulated time).
  virtual base::Duration watchdog_timeout() const = 0;
};

struct BackendFactory {
  std::string name;
  std::function<std::unique_ptr<ContractBackend>()> make;
};

inline std::string backend_name(const ::testing::TestParamInfo<BackendFactory>& info)
{
  return info.param.name;
}

class MachineContract : public ::testing::TestWithParam<BackendFactory> {
 protected:
  void SetUp() override;
  /// Scans every `step` for `total` simulated time, asserting every scan succeeds; returns the last.
  InputSnapshot scan_for(base::Duration total, base::Duration step);
  /// Scans (succeeding) until `pred` holds or `limit` simulated time passed.
  InputSnapshot scan_until(const std::function<bool(const InputSnapshot&)>& pred, base::Duration limit);
  InputSnapshot scan_ok();
  std::unique_ptr<ContractBackend> backend_;
};

}  // namespace thermoform::drivers::testing
