#pragma once
// A scripted MachinePort for the sequencer's unit tests: inputs set by the test, outputs read back.

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "thermoform/base/clock.hpp"
#include "thermoform/daemon_core/machine_port.hpp"

namespace thermoform::daemon_core::testing {

class FakeMachine final : public MachinePort {
 public:
  MachineInputs inputs = [] {
    MachineInputs in;
    in.connected = true;
    return in;
  }();
  bool heater = false;
  bool pump = false;
  bool fail_outputs = false;
  std::chrono::milliseconds pulse_limit{0};
  int all_off_calls = 0;
  /// A bus that no longer answers: each failing write (and all_off's two) takes this long on `bus_clock`.
  base::VirtualClock* bus_clock = nullptr;
  std::chrono::milliseconds write_timeout{0};
  /// Real time a scan holds the "bus" (a slow RTU line): `transactions` slices, and between two of them
  /// the scan gives up when the interrupt flag is set, as the Modbus driver does.
  std::chrono::milliseconds scan_delay{0};
  int transactions = 3;
  const std::atomic<bool>* interrupt = nullptr;
  int interrupted_scans = 0;

  MachineInputs scan() override
  {
    for (int t = 0; scan_delay.count() > 0 && t < transactions; ++t) {
      if (t > 0 && interrupt != nullptr && interrupt->load()) {
        ++interrupted_scans;
        MachineInputs given_up;
        given_up.interrupted = true;
        return given_up;
      }
      std::this_thread::sleep_for(scan_delay / transactions);
    }
    MachineInputs in = inputs;
    in.heater_on = in.connected && heater;
    in.pump_on = in.connected && pump;
    return in;
  }
  void set_heater(bool on) override
  {
    if (fail_outputs || !inputs.connected) {
      time_out();
      throw std::runtime_error("no answer");
    }
    heater = on;
  }
  void time_out()
  {
    if (bus_clock != nullptr) {
      bus_clock->advance(write_timeout);
    }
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
    if (fail_outputs) {
      time_out();
      time_out();
    }
    heater = false;
    pump = false;
  }
  void set_scan_interrupt(const std::atomic<bool>* flag) override { interrupt = flag; }
  [[nodiscard]] std::string describe() const override { return "fake"; }
  [[nodiscard]] bool is_simulated() const override { return true; }
};

}  // namespace thermoform::daemon_core::testing
