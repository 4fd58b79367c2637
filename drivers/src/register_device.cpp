#include "register_device.hpp"

#include <fmt/format.h>

#include <cmath>

#include "thermoform/drivers/modbus_map.hpp"

namespace thermoform::drivers::detail {

namespace mm = modbus_map;

namespace {

bool loses_connection(ErrorCode code)
{
  return code == ErrorCode::timeout || code == ErrorCode::disconnected || code == ErrorCode::bad_reply ||
         code == ErrorCode::io_error;
}

}  // namespace

std::string address_label(const SignalBinding& b)
{
  const char* kind = "";
  switch (b.kind) {
    case BindingKind::coil:
      kind = "coil";
      break;
    case BindingKind::discrete_input:
      kind = "discrete input";
      break;
    case BindingKind::input_register:
      kind = "input register";
      break;
    case BindingKind::gpio_line:
      kind = "line";
      break;
    case BindingKind::serial_value:
      return fmt::format("{}", base::name_of(b.signal));
  }
  return fmt::format("{} {} ({})", kind, b.address, base::name_of(b.signal));
}

RegisterDevice::RegisterDevice(const DeviceSpec& spec, std::unique_ptr<RegisterTransport> transport,
                               const base::Clock& clock)
    : spec_(spec), transport_(std::move(transport)), clock_(clock), backoff_(spec.reconnect_min)
{
  description_ = transport_->describe();
  next_attempt_ = clock_.now();
  // The safety registers are always read: pulse time and status bits follow the clip height.
  registers_.include(mm::register_clip_height);
  registers_.include(mm::register_status);
}

RegisterDevice::~RegisterDevice()
{
  if (open_) {
    transport_->close();
  }
}

void RegisterDevice::bind(const SignalBinding& binding)
{
  switch (binding.kind) {
    case BindingKind::coil:
      coils_.include(binding.address);
      break;
    case BindingKind::discrete_input:
      inputs_.include(binding.address);
      break;
    case BindingKind::input_register:
      registers_.include(binding.address);
      break;
    default:
      break;
  }
}

Error RegisterDevice::fail(const std::string& address, const TransferError& e)
{
  if (loses_connection(e.code)) {
    transport_->close();
    open_ = false;
    valid_ = false;
    state_ = ConnectionState::reconnecting;
    next_attempt_ = clock_.now() + backoff_;
    backoff_ = std::min(backoff_ * 2, spec_.reconnect_max);
  }
  return Error::make(description_, address, e.code, e.problem, e.detail_code);
}

Status RegisterDevice::write_holding(int address, std::uint16_t value, const std::string& label)
{
  if (auto e = transport_->write_register(address, value)) {
    return fail(fmt::format("holding register {} ({})", address, label), *e);
  }
  return {};
}

Status RegisterDevice::ensure_connected()
{
  if (open_) {
    return {};
  }
  auto now = clock_.now();
  if (now < next_attempt_) {
    auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(next_attempt_ - now).count();
    return Error::make(description_, "", ErrorCode::disconnected,
                       fmt::format("not connected (next reconnect attempt in {} ms)", wait_ms));
  }
  if (auto e = transport_->connect()) {
    state_ = ConnectionState::reconnecting;
    next_attempt_ = now + backoff_;
    backoff_ = std::min(backoff_ * 2, spec_.reconnect_max);
    return Error::make(description_, "", e->code, e->problem, e->detail_code);
  }
  open_ = true;
  // The watchdog timeout and any armed pulse limit are (re)written on every connect: a device that
  // rebooted meanwhile must not run unguarded.
  auto wd_ms = std::chrono::duration_cast<std::chrono::milliseconds>(spec_.watchdog_timeout).count();
  if (auto s = write_holding(mm::holding_watchdog_timeout_ms, static_cast<std::uint16_t>(wd_ms),
                             "watchdog timeout");
      !s) {
    return s;
  }
  if (armed_limit_) {
    if (auto s = arm_pulse_limit(*armed_limit_); !s) {
      return s;
    }
  }
  state_ = ConnectionState::connected;
  backoff_ = spec_.reconnect_min;
  return {};
}

std::optional<Error> RegisterDevice::interrupted() const
{
  if (interrupt_ == nullptr || !interrupt_->load()) {
    return std::nullopt;
  }
  return Error::make(description_, "", ErrorCode::interrupted,
                     "scan given up between two transactions: a more urgent request is waiting");
}

Status RegisterDevice::refresh()
{
  if (auto s = ensure_connected(); !s) {
    return s;
  }
  if (coils_.count() > 0) {
    coil_values_.resize(static_cast<std::size_t>(coils_.count()));
    if (auto e = transport_->read_bits(Table::coils, coils_.first, coils_.count(), coil_values_.data())) {
      return fail(fmt::format("coils {}..{}", coils_.first, coils_.last), *e);
    }
  }
  if (auto e = interrupted()) {
    return *e;
  }
  if (inputs_.count() > 0) {
    input_values_.resize(static_cast<std::size_t>(inputs_.count()));
    if (auto e = transport_->read_bits(Table::discrete_inputs, inputs_.first, inputs_.count(),
                                       input_values_.data())) {
      return fail(fmt::format("discrete inputs {}..{}", inputs_.first, inputs_.last), *e);
    }
  }
  if (auto e = interrupted()) {
    return *e;
  }
  register_values_.resize(static_cast<std::size_t>(registers_.count()));
  if (auto e = transport_->read_words(Table::input_registers, registers_.first, registers_.count(),
                                      register_values_.data())) {
    return fail(fmt::format("input registers {}..{}", registers_.first, registers_.last), *e);
  }
  auto reg = [&](int a) { return register_values_[static_cast<std::size_t>(a - registers_.first)]; };
  std::uint16_t status = reg(mm::register_status);
  safety_ = DeviceSafety{reg(mm::register_heater_pulse) / 10.0, (status & mm::status_watchdog_tripped) != 0,
                         (status & mm::status_pulse_limit_reached) != 0};
  valid_ = true;
  state_ = ConnectionState::connected;
  return {};
}

Result<std::optional<double>> RegisterDevice::value(const SignalBinding& b) const
{
  if (!valid_) {
    return Error::make(description_, address_label(b), ErrorCode::disconnected, "no reading (not connected)");
  }
  switch (b.kind) {
    case BindingKind::coil:
      return std::optional<double>(coil_values_[static_cast<std::size_t>(b.address - coils_.first)] ? 1.0
                                                                                                    : 0.0);
    case BindingKind::discrete_input:
      return std::optional<double>(input_values_[static_cast<std::size_t>(b.address - inputs_.first)] ? 1.0
                                                                                                      : 0.0);
    case BindingKind::input_register: {
      std::uint16_t raw = register_values_[static_cast<std::size_t>(b.address - registers_.first)];
      if (b.absent_value && raw == *b.absent_value) {
        return std::optional<double>();
      }
      double v = b.is_signed ? static_cast<double>(static_cast<std::int16_t>(raw)) : static_cast<double>(raw);
      return std::optional<double>(v * b.scale + b.offset);
    }
    default:
      return Error::make(description_, address_label(b), ErrorCode::unsupported,
                         "binding kind not served by a register device");
  }
}

Status RegisterDevice::write(const SignalBinding& b, bool on)
{
  if (auto s = ensure_connected(); !s) {
    return s;
  }
  if (auto e = transport_->write_coil(b.address, on)) {
    return fail(address_label(b), *e);
  }
  return {};
}

Status RegisterDevice::arm_pulse_limit(base::Duration limit)
{
  armed_limit_ = limit;
  if (!open_) {
    return ensure_connected();  // writes the armed limit on connect
  }
  double tenths = std::ceil(std::chrono::duration<double>(limit).count() * 10.0 - 1e-9);
  if (tenths > 65535.0) {
    return Error::make(description_, "holding register 1 (heater pulse limit)", ErrorCode::invalid_argument,
                       fmt::format("{:.1f} s exceeds the register's 6553.5 s", tenths / 10.0));
  }
  return write_holding(mm::holding_heater_pulse_limit, static_cast<std::uint16_t>(tenths),
                       "heater pulse limit");
}

Status RegisterDevice::clear_latches()
{
  if (auto s = ensure_connected(); !s) {
    return s;
  }
  return write_holding(mm::holding_clear_status, 1, "clear status");
}

// ---- in-process transport ----

Transfer InProcessTransport::check() const
{
  if (!link_up_ || !open_) {
    return TransferError{ErrorCode::disconnected, "connection lost (link dropped)"};
  }
  if (!answering_) {
    return TransferError{ErrorCode::timeout, "no reply within the response timeout"};
  }
  return std::nullopt;
}

Transfer InProcessTransport::connect()
{
  if (!link_up_) {
    return TransferError{ErrorCode::disconnected, "connect: link down"};
  }
  open_ = true;
  return std::nullopt;
}

Transfer InProcessTransport::read_bits(Table table, int address, int count, std::uint8_t* bits)
{
  if (auto e = check()) {
    return e;
  }
  int rc = table == Table::coils ? former_.read_coils(address, count, bits)
                                 : former_.read_discrete_inputs(address, count, bits);
  return rc == 0 ? Transfer{} : Transfer{modbus_exception(rc)};
}

Transfer InProcessTransport::read_words(Table table, int address, int count, std::uint16_t* words)
{
  if (auto e = check()) {
    return e;
  }
  int rc = table == Table::input_registers ? former_.read_input_registers(address, count, words)
                                           : former_.read_holding_registers(address, count, words);
  return rc == 0 ? Transfer{} : Transfer{modbus_exception(rc)};
}

Transfer InProcessTransport::write_coil(int address, bool on)
{
  if (auto e = check()) {
    return e;
  }
  int rc = former_.write_coil(address, on);
  return rc == 0 ? Transfer{} : Transfer{modbus_exception(rc)};
}

Transfer InProcessTransport::write_register(int address, std::uint16_t value)
{
  if (auto e = check()) {
    return e;
  }
  int rc = former_.write_register(address, value);
  return rc == 0 ? Transfer{} : Transfer{modbus_exception(rc)};
}

const char* modbus_exception_name(int code) noexcept
{
  switch (code) {
    case 1:
      return "ILLEGAL FUNCTION";
    case 2:
      return "ILLEGAL DATA ADDRESS";
    case 3:
      return "ILLEGAL DATA VALUE";
    case 4:
      return "SERVER DEVICE FAILURE";
    case 5:
      return "ACKNOWLEDGE";
    case 6:
      return "SERVER DEVICE BUSY";
    case 7:
      return "NEGATIVE ACKNOWLEDGE";
    case 8:
      return "MEMORY PARITY ERROR";
    case 10:
      return "GATEWAY PATH UNAVAILABLE";
    case 11:
      return "GATEWAY TARGET DEVICE FAILED TO RESPOND";
    default:
      return "UNKNOWN EXCEPTION";
  }
}

TransferError modbus_exception(int code)
{
  return TransferError{ErrorCode::device_exception,
                       fmt::format("exception {} {}", code, modbus_exception_name(code)), code};
}

}  // namespace thermoform::drivers::detail
