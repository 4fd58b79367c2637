#pragma once
// A scripted MachinePort for the sequencer's unit tests: inputs set by the test, outputs read back.

#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

#include "thermoform/daemon_core/machine_port.hpp"

namespace thermoform::daemon_core::testing {

class FakeMachine final : public MachinePort {
 public:
  MachineInputs inputs{true, 0.0, false, false, false, false, ""};
  bool heater = false;
  bool pump = false;
  bool fail_outputs = false;
  std::chrono::milliseconds pulse_limit{0};
  int all_off_calls = 0;

  MachineInputs scan() override
  {
    MachineInputs in = inputs;
    in.heater_on = in.connected && heater;
    in.pump_on = in.connected && pump;
    return in;
  }
  void set_heater(bool on) override
  {
    if (fail_outputs || !inputs.connected) {
      throw std::runtime_error("no answer");
    }
    heater = on;
  }
  void set_pump(bool on) override
  {
    if (fail_outputs || !inputs.connected) {
      throw std::runtime_error("no answer");
    }
    pump = on;
  }
  void arm_heater_pulse_limit(std::chrono::milliseconds limit) override { pulse_limit = limit; }
  void all_off() noexcept override
  {
    ++all_off_calls;
    heater = false;
    pump = false;
  }
  [[nodiscard]] std::string describe() const override { return "fake"; }
  [[nodiscard]] bool is_simulated() const override { return true; }
};

}  // namespace thermoform::daemon_core::testing
