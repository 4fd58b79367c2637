#pragma once

// Internal: a device that speaks the register map (Modbus TCP/RTU, or the in-process mock).

#include <memory>
#include <vector>

#include "device.hpp"
#include "register_transport.hpp"

namespace thermoform::drivers::detail {

class RegisterDevice final : public Device {
 public:
  RegisterDevice(const DeviceSpec& spec, std::unique_ptr<RegisterTransport> transport,
                 const base::Clock& clock);
  ~RegisterDevice() override;
  [[nodiscard]] std::string describe() const override { return description_; }
  void bind(const SignalBinding& binding) override;
  Status refresh() override;
  [[nodiscard]] Result<std::optional<double>> value(const SignalBinding& binding) const override;
  Status write(const SignalBinding& binding, bool on) override;
  [[nodiscard]] std::optional<DeviceSafety> safety() const override { return safety_; }
  Status arm_pulse_limit(base::Duration limit) override;
  Status clear_latches() override;
  [[nodiscard]] ConnectionState connection() const override { return state_; }
  void set_scan_interrupt(const std::atomic<bool>* flag) override { interrupt_ = flag; }
  RegisterTransport& transport() { return *transport_; }

 private:
  struct Range {
    int first = -1, last = -1;
    void include(int a)
    {
      first = first < 0 ? a : std::min(first, a);
      last = std::max(last, a);
    }
    [[nodiscard]] int count() const { return first < 0 ? 0 : last - first + 1; }
  };
  Status ensure_connected();
  Error fail(const std::string& address, const TransferError& e);
  Status write_holding(int address, std::uint16_t value, const std::string& label);
  /// The error a refresh gives up with when the interrupt flag is set, nullopt to go on.
  [[nodiscard]] std::optional<Error> interrupted() const;

  DeviceSpec spec_;
  std::unique_ptr<RegisterTransport> transport_;
  const base::Clock& clock_;
  std::string description_;
  ConnectionState state_ = ConnectionState::disconnected;
  bool open_ = false;
  base::TimePoint next_attempt_{};
  base::Duration backoff_;
  std::optional<base::Duration> armed_limit_;
  bool valid_ = false;  ///< the cached values come from a successful refresh
  Range coils_, inputs_, registers_;
  std::vector<std::uint8_t> coil_values_, input_values_;
  std::vector<std::uint16_t> register_values_;
  std::optional<DeviceSafety> safety_;
  const std::atomic<bool>* interrupt_ = nullptr;
};

}  // namespace thermoform::drivers::detail
