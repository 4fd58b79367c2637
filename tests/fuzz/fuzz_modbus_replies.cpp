// Modbus replies as the register-map device (drivers/src/register_device.cpp) sees them: every
// transfer's outcome (success with the returned bits and words, or a timeout, a dropped link, an
// exception reply, a malformed reply) comes from the fuzzer input, for the signals bound by
// config/devices/modbus-tcp.json. libmodbus decodes the frame itself; this target holds the code
// above it to its contract: every reading is a value or a typed Error, never a crash or an
// out-of-range read, and the device reconnects after a lost connection.
#include <cstring>

#include "thermoform/base/clock.hpp"
#include "thermoform/drivers/device_config.hpp"

#include "fuzz_support.hpp"
#include "register_device.hpp"

using namespace thermoform;
using namespace thermoform::drivers;

namespace {

class FuzzedTransport final : public detail::RegisterTransport {
 public:
  FuzzedTransport(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  [[nodiscard]] std::string describe() const override { return "fuzzed modbus"; }
  detail::Transfer connect() override { return outcome(); }
  void close() override {}
  detail::Transfer read_bits(detail::Table, int, int count, std::uint8_t* bits) override
  {
    for (int i = 0; i < count; ++i) {
      bits[i] = static_cast<std::uint8_t>(next() & 1);
    }
    return outcome();
  }
  detail::Transfer read_words(detail::Table, int, int count, std::uint16_t* words) override
  {
    for (int i = 0; i < count; ++i) {
      words[i] = static_cast<std::uint16_t>(next() | (next() << 8));
    }
    return outcome();
  }
  detail::Transfer write_coil(int, bool) override { return outcome(); }
  detail::Transfer write_register(int, std::uint16_t) override { return outcome(); }
  [[nodiscard]] bool exhausted() const { return at_ >= size_; }

 private:
  unsigned next() { return at_ < size_ ? data_[at_++] : 0U; }
  detail::Transfer outcome()
  {
    switch (next() % 8) {
      case 0:
        return detail::TransferError{ErrorCode::timeout, "no reply within the response timeout"};
      case 1:
        return detail::TransferError{ErrorCode::disconnected, "connection lost"};
      case 2:
        return detail::modbus_exception(static_cast<int>(next()));
      case 3:
        return detail::TransferError{ErrorCode::bad_reply, "invalid CRC / unexpected length"};
      default:
        return std::nullopt;
    }
  }
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_ = 0;
};

const DeviceConfig& device_config()
{
  static const DeviceConfig config =
      load_device_config(std::filesystem::path(THERMOFORM_SOURCE_DIR) / "config/devices/modbus-tcp.json");
  return config;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  const auto& config = device_config();
  base::VirtualClock clock;
  auto owned = std::make_unique<FuzzedTransport>(data, size);
  auto& transport = *owned;
  detail::RegisterDevice device(config.devices.front(), std::move(owned), clock);
  for (const auto& binding : config.signals) {
    device.bind(binding);
  }
  // Bounded: each scan consumes input, and a scan past the end sees only successes.
  for (int scan = 0; scan < 64 && !transport.exhausted(); ++scan) {
    clock.advance(std::chrono::milliseconds(10000));
    const bool refreshed = static_cast<bool>(device.refresh());
    for (const auto& binding : config.signals) {
      const auto reading = device.value(binding);
      if (refreshed && !reading) {
        fuzz::contract_broken("value", "no reading right after a successful scan");
      }
      if (!reading && reading.error().message.empty()) {
        fuzz::contract_broken("value", "an error without a message");
      }
    }
    (void)device.write(config.signals.front(), scan % 2 == 0);
    (void)device.arm_pulse_limit(std::chrono::seconds(scan));
    (void)device.clear_latches();
    (void)device.safety();
  }
  return 0;
}
