// The contract suite on the in-process mock backend (virtual clock: no sleeping).
#include "thermoform/drivers/mock.hpp"

#include "support/contract.hpp"

namespace thermoform::drivers::testing {
namespace {

class MockBackend final : public ContractBackend {
 public:
  MockBackend()
      : machine_(
            open_mock_machine(load_device_config(THERMOFORM_SOURCE_DIR "/config/devices/mock.json"), clock_))
  {
    // The contract drives the operator explicitly.
    auto b = machine_->machine_operator().behaviour();
    b.mode = OperatorBehaviour::Mode::prompted;
    machine_->machine_operator().set_behaviour(b);
  }
  MachineIo& io() override { return *machine_; }
  void elapse(base::Duration simulated) override { clock_.advance(simulated); }
  std::string control(const std::string& command) override
  {
    return apply_former_command(machine_->former(), command).value_or("error: not a mock command");
  }
  base::Duration watchdog_timeout() const override { return std::chrono::milliseconds(1000); }

 private:
  base::VirtualClock clock_;
  std::unique_ptr<MockMachine> machine_;
};

INSTANTIATE_TEST_SUITE_P(Mock, MachineContract,
                         ::testing::Values(BackendFactory{"mock",
                                                          [] { return std::make_unique<MockBackend>(); }}),
                         backend_name);

}  // namespace
}  // namespace thermoform::drivers::testing
