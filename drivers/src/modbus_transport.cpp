// libmodbus client transport (TCP and RTU). The only file of the client side that includes libmodbus.
#include <fmt/format.h>
#include <modbus/modbus.h>

#include <cerrno>
#include <cstring>

#include "register_transport.hpp"

namespace thermoform::drivers::detail {

namespace {

TransferError classify(int err, const char* what)
{
  if (err > MODBUS_ENOBASE && err < MODBUS_ENOBASE + MODBUS_EXCEPTION_MAX) {
    return modbus_exception(err - MODBUS_ENOBASE);
  }
  std::string problem = fmt::format("{}: {}", what, modbus_strerror(err));
  switch (err) {
    case ETIMEDOUT:
      return {ErrorCode::timeout, fmt::format("{}: no reply within the response timeout", what), err};
    case EMBBADCRC:
    case EMBBADDATA:
    case EMBBADEXC:
    case EMBMDATA:
    case EMBBADSLAVE:
      return {ErrorCode::bad_reply, problem, err};
    case ECONNRESET:
    case ECONNREFUSED:
    case EPIPE:
    case ENOTCONN:
    case EBADF:
    case ECONNABORTED:
    case EHOSTUNREACH:
    case ENETUNREACH:
      return {ErrorCode::disconnected, problem, err};
    default:
      return {ErrorCode::io_error, problem, err};
  }
}

class LibmodbusTransport final : public RegisterTransport {
 public:
  explicit LibmodbusTransport(const DeviceSpec& spec) : spec_(spec)
  {
    if (spec.driver == DriverKind::modbus_tcp) {
      description_ = fmt::format("modbus tcp {}:{} unit {}", spec.host, spec.port, spec.unit_id);
    } else {
      description_ = fmt::format("modbus rtu {} unit {}", spec.serial_port, spec.unit_id);
    }
  }
  ~LibmodbusTransport() override { close(); }
  LibmodbusTransport(const LibmodbusTransport&) = delete;
  LibmodbusTransport& operator=(const LibmodbusTransport&) = delete;

  [[nodiscard]] std::string describe() const override { return description_; }

  Transfer connect() override
  {
    close();
    if (spec_.driver == DriverKind::modbus_tcp) {
      ctx_ = modbus_new_tcp(spec_.host.c_str(), spec_.port);
    } else {
      ctx_ = modbus_new_rtu(spec_.serial_port.c_str(), spec_.baud, spec_.parity, spec_.data_bits,
                            spec_.stop_bits);
    }
    if (ctx_ == nullptr) {
      return classify(errno, "create context");
    }
    modbus_set_slave(ctx_, spec_.unit_id);
    auto us = std::chrono::duration_cast<std::chrono::microseconds>(spec_.response_timeout).count();
    modbus_set_response_timeout(ctx_, static_cast<std::uint32_t>(us / 1000000),
                                static_cast<std::uint32_t>(us % 1000000));
    if (modbus_connect(ctx_) == -1) {
      int err = errno;
      close();
      auto e = classify(err, "connect");
      if (e.code == ErrorCode::io_error || e.code == ErrorCode::timeout) {
        e.code = ErrorCode::disconnected;
      }
      return e;
    }
    if (spec_.driver == DriverKind::modbus_rtu) {
      modbus_flush(ctx_);
    }
    return std::nullopt;
  }

  void close() override
  {
    if (ctx_ != nullptr) {
      modbus_close(ctx_);
      modbus_free(ctx_);
      ctx_ = nullptr;
    }
  }

  Transfer read_bits(Table table, int address, int count, std::uint8_t* bits) override
  {
    if (ctx_ == nullptr) {
      return TransferError{ErrorCode::disconnected, "not connected"};
    }
    int rc = table == Table::coils ? modbus_read_bits(ctx_, address, count, bits)
                                   : modbus_read_input_bits(ctx_, address, count, bits);
    return rc == count ? Transfer{} : Transfer{classify(rc == -1 ? errno : EMBBADDATA, "read")};
  }

  Transfer read_words(Table table, int address, int count, std::uint16_t* words) override
  {
    if (ctx_ == nullptr) {
      return TransferError{ErrorCode::disconnected, "not connected"};
    }
    int rc = table == Table::input_registers ? modbus_read_input_registers(ctx_, address, count, words)
                                             : modbus_read_registers(ctx_, address, count, words);
    return rc == count ? Transfer{} : Transfer{classify(rc == -1 ? errno : EMBBADDATA, "read")};
  }

  Transfer write_coil(int address, bool on) override
  {
    if (ctx_ == nullptr) {
      return TransferError{ErrorCode::disconnected, "not connected"};
    }
    int rc = modbus_write_bit(ctx_, address, on ? 1 : 0);
    return rc == 1 ? Transfer{} : Transfer{classify(rc == -1 ? errno : EMBBADDATA, "write")};
  }

  Transfer write_register(int address, std::uint16_t value) override
  {
    if (ctx_ == nullptr) {
      return TransferError{ErrorCode::disconnected, "not connected"};
    }
    int rc = modbus_write_register(ctx_, address, value);
    return rc == 1 ? Transfer{} : Transfer{classify(rc == -1 ? errno : EMBBADDATA, "write")};
  }

 private:
  DeviceSpec spec_;
  std::string description_;
  modbus_t* ctx_ = nullptr;
};

}  // namespace

std::unique_ptr<RegisterTransport> make_libmodbus_transport(const DeviceSpec& spec)
{
  return std::make_unique<LibmodbusTransport>(spec);
}

}  // namespace thermoform::drivers::detail
