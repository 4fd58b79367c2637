#pragma once

#include <memory>

#include "thermoform/drivers/device_config.hpp"
#include "thermoform/drivers/machine_io.hpp"
#include "thermoform/drivers/simulated_former.hpp"

namespace thermoform::drivers {

/// The in-process mock backend: a MachineIo whose device is a SimulatedFormer on the injected clock,
/// reached through the same register-level driver as Modbus (only the transport differs), so the mock
/// behaves like the real driver. drop_link(), restore_link() and set_answering() may be called from
/// any thread. Tests and the demo reach the simulation through former(): prompt the
/// operator, inject faults, inspect the physical state. Advance the base::VirtualClock between scans.
class MockMachine : public MachineIo {
 public:
  /// The simulated machine (thread-safe; may be used from another thread than the scan loop).
  virtual SimulatedFormer& former() = 0;
  /// Shorthand for former().machine_operator().
  SimulatedOperator& machine_operator() { return former().machine_operator(); }
  /// Makes the transport fail: while dropped, every call fails with ErrorCode::disconnected (as a lost
  /// TCP connection would), and reconnection succeeds only after restore_link().
  virtual void drop_link() = 0;
  /// Ends drop_link().
  virtual void restore_link() = 0;
  /// While false, the device stops answering: every call fails with ErrorCode::timeout (mockdev's
  /// stop-answering), and the driver drops and re-opens the connection as it would over Modbus.
  virtual void set_answering(bool answering) = 0;
};

/// Opens a mock machine from a config whose only device has driver "mock" (config/devices/mock.json).
/// Throws base::JsonError otherwise. `clock` must outlive the result.
[[nodiscard]] std::unique_ptr<MockMachine> open_mock_machine(const DeviceConfig& config,
                                                             const base::Clock& clock);

/// A ready mock machine with the default register map binding (as config/devices/mock.json), for tests.
[[nodiscard]] std::unique_ptr<MockMachine> open_default_mock_machine(const base::Clock& clock,
                                                                     FormerParams params = {},
                                                                     OperatorBehaviour behaviour = {});

}  // namespace thermoform::drivers
