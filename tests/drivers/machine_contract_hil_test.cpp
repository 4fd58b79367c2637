// The contract suite over real Modbus against a spawned thermoform-mockdev: TCP on loopback, and RTU
// over a socat pty pair.
#include "support/modbus_backends.hpp"

namespace thermoform::drivers::testing {
namespace {

INSTANTIATE_TEST_SUITE_P(Modbus, MachineContract,
                         ::testing::Values(BackendFactory{"tcp", [] { return make_modbus_backend(false); }},
                                           BackendFactory{"rtu", [] { return make_modbus_backend(true); }}),
                         backend_name);

}  // namespace
}  // namespace thermoform::drivers::testing
