#pragma once

// Internal: the wire under the register-map device: libmodbus TCP/RTU, or the in-process simulation.

#include <cstdint>
#include <memory>
#include <string>

#include "thermoform/drivers/device_config.hpp"
#include "thermoform/drivers/result.hpp"
#include "thermoform/drivers/simulated_former.hpp"

namespace thermoform::drivers::detail {

enum class Table { coils, discrete_inputs, input_registers, holding_registers };

/// One failed transfer; the device turns it into an Error naming the address.
struct TransferError {
  ErrorCode code;
  std::string problem;
  int detail_code = 0;
};

/// Success (nullopt) or the failure of one transfer.
using Transfer = std::optional<TransferError>;

class RegisterTransport {
 public:
  virtual ~RegisterTransport() = default;
  [[nodiscard]] virtual std::string describe() const = 0;
  virtual Transfer connect() = 0;
  virtual void close() = 0;
  virtual Transfer read_bits(Table table, int address, int count, std::uint8_t* bits) = 0;
  virtual Transfer read_words(Table table, int address, int count, std::uint16_t* words) = 0;
  virtual Transfer write_coil(int address, bool on) = 0;
  virtual Transfer write_register(int address, std::uint16_t value) = 0;
};

/// The Modbus exception name, e.g. "ILLEGAL DATA ADDRESS".
const char* modbus_exception_name(int code) noexcept;

/// A TransferError for Modbus exception `code`: "exception 2 ILLEGAL DATA ADDRESS".
TransferError modbus_exception(int code);

std::unique_ptr<RegisterTransport> make_libmodbus_transport(const DeviceSpec& spec);

/// The in-process transport to a simulation; `link_up` false simulates a lost connection.
class InProcessTransport final : public RegisterTransport {
 public:
  explicit InProcessTransport(SimulatedFormer& former) : former_(former) {}
  [[nodiscard]] std::string describe() const override { return "mock"; }
  Transfer connect() override;
  void close() override { open_ = false; }
  Transfer read_bits(Table table, int address, int count, std::uint8_t* bits) override;
  Transfer read_words(Table table, int address, int count, std::uint16_t* words) override;
  Transfer write_coil(int address, bool on) override;
  Transfer write_register(int address, std::uint16_t value) override;
  void set_link(bool up) { link_up_ = up; }

 private:
  Transfer check() const;
  SimulatedFormer& former_;
  bool open_ = false;
  bool link_up_ = true;
};

}  // namespace thermoform::drivers::detail
