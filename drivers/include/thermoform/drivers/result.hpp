#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#include "thermoform/base/error_code.hpp"

namespace thermoform::drivers {

/// What kind of failure a driver call met (timeout, disconnected, device_exception, ...); the caller
/// decides (retry, stop the job, latch off). The project's one error-code enum, named by base::name_of.
using ErrorCode = base::ErrorCode;

/// A failed driver call. `message` is the one line to log or show, naming device, address and problem:
/// "modbus tcp 127.0.0.1:1502 unit 1: coil 0 (heater): exception 2 ILLEGAL DATA ADDRESS".
struct Error {
  std::string device;   ///< e.g. "modbus tcp 127.0.0.1:1502 unit 1", "mock", "gpio gpiochip0"
  std::string address;  ///< e.g. "coil 0 (heater)", "line 17 (pump)"; empty if device-wide
  ErrorCode code = ErrorCode::io_error;
  std::string message;  ///< "<device>: <address>: <problem>" (address part omitted when empty)
  int detail_code = 0;  ///< the Modbus exception code for device_exception, errno for io_error, else 0

  /// Builds an Error whose message is "<device>: <address>: <problem>".
  [[nodiscard]] static Error make(std::string device, std::string address, ErrorCode code,
                                  const std::string& problem, int detail_code = 0);
};

/// Either a value or an Error (g++ 12 has no std::expected). Accessing the wrong side asserts.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  [[nodiscard]] bool ok() const noexcept { return v_.index() == 0; }
  explicit operator bool() const noexcept { return ok(); }
  [[nodiscard]] const T& value() const&
  {
    assert(ok());
    return std::get<0>(v_);
  }
  [[nodiscard]] T& value() &
  {
    assert(ok());
    return std::get<0>(v_);
  }
  [[nodiscard]] T&& value() &&
  {
    assert(ok());
    return std::get<0>(std::move(v_));
  }
  [[nodiscard]] const Error& error() const
  {
    assert(!ok());
    return std::get<1>(v_);
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::variant<T, Error> v_;
};

/// Success or an Error, for calls that return nothing.
class [[nodiscard]] Status {
 public:
  Status() = default;                                ///< success
  Status(Error error) : error_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  /// Success.
  [[nodiscard]] static Status success() { return {}; }
  [[nodiscard]] bool ok() const noexcept { return !error_.has_value(); }
  explicit operator bool() const noexcept { return ok(); }
  [[nodiscard]] const Error& error() const
  {
    assert(!ok());
    return *error_;
  }

 private:
  std::optional<Error> error_;
};

}  // namespace thermoform::drivers
