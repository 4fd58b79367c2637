#include "thermoform/drivers/gpio.hpp"

#include <fmt/format.h>

#include <gpiod.hpp>

#include "device.hpp"

namespace thermoform::drivers {

bool Debouncer::update(bool raw, base::TimePoint now)
{
  if (!initialized_) {
    initialized_ = true;
    value_ = raw;
    return value_;
  }
  if (raw == value_) {
    pending_ = false;
  } else if (!pending_) {
    pending_ = true;
    pending_since_ = now;
  }
  if (pending_ && now - pending_since_ >= stable_for_) {
    value_ = raw;
    pending_ = false;
  }
  return value_;
}

namespace {

class GpiodLines final : public GpioLines {
 public:
  GpiodLines(gpiod::chip chip, std::string name) : chip_(std::move(chip)), name_(std::move(name)) {}

  Status request_output(int offset, bool level) override
  {
    return guard(offset, [&] {
      gpiod::line line = chip_.get_line(static_cast<unsigned>(offset));
      line.request({"thermoform", gpiod::line_request::DIRECTION_OUTPUT, 0}, level ? 1 : 0);
      lines_[offset] = line;
    });
  }
  Status request_input(int offset) override
  {
    return guard(offset, [&] {
      gpiod::line line = chip_.get_line(static_cast<unsigned>(offset));
      line.request({"thermoform", gpiod::line_request::DIRECTION_INPUT, 0});
      lines_[offset] = line;
    });
  }
  Result<bool> get_level(int offset) override
  {
    bool level = false;
    auto s = guard(offset, [&] { level = lines_.at(offset).get_value() != 0; });
    if (!s) {
      return s.error();
    }
    return level;
  }
  Status set_level(int offset, bool level) override
  {
    return guard(offset, [&] { lines_.at(offset).set_value(level ? 1 : 0); });
  }

 private:
  template <class F>
  Status guard(int offset, F&& f)
  {
    try {
      f();
      return {};
    } catch (const std::system_error& e) {
      return Error::make("gpio " + name_, fmt::format("line {}", offset), ErrorCode::io_error, e.what(),
                         e.code().value());
    } catch (const std::exception& e) {
      return Error::make("gpio " + name_, fmt::format("line {}", offset), ErrorCode::io_error, e.what());
    }
  }
  gpiod::chip chip_;
  std::string name_;
  std::map<int, gpiod::line> lines_;
};

}  // namespace

Result<std::unique_ptr<GpioLines>> open_gpiod_lines(const DeviceSpec& spec)
{
  try {
    gpiod::chip chip(spec.chip);
    return std::unique_ptr<GpioLines>(std::make_unique<GpiodLines>(std::move(chip), spec.chip));
  } catch (const std::exception& e) {
    return Error::make("gpio " + spec.chip, "", ErrorCode::io_error, fmt::format("open: {}", e.what()));
  }
}

GpioBank::GpioBank(const DeviceSpec& spec, const base::Clock& clock, GpioOpener opener)
    : spec_(spec), clock_(clock), opener_(std::move(opener)), backoff_(spec.reconnect_min)
{
  next_attempt_ = clock_.now();
}

void GpioBank::add_output(int offset, bool active_low, const std::string& label)
{
  bank_[offset] = Line{true, active_low, label, Debouncer(spec_.debounce), std::nullopt};
}

void GpioBank::add_input(int offset, bool active_low, const std::string& label)
{
  bank_[offset] = Line{false, active_low, label, Debouncer(spec_.debounce), std::nullopt};
}

std::string GpioBank::line_label(int offset) const
{
  auto it = bank_.find(offset);
  return it == bank_.end() ? fmt::format("line {}", offset)
                           : fmt::format("line {} ({})", offset, it->second.label);
}

Error GpioBank::line_error(int offset, const Error& e)
{
  // A failing line request or read means the chip is gone or busy: drop it and retry with backoff.
  lines_.reset();
  state_ = ConnectionState::reconnecting;
  next_attempt_ = clock_.now() + backoff_;
  backoff_ = std::min(backoff_ * 2, spec_.reconnect_max);
  // Keep the lower layer's words, re-prefixed with this bank's line label.
  std::string prefix = e.address.empty() ? e.device + ": " : e.device + ": " + e.address + ": ";
  std::string problem = e.message.rfind(prefix, 0) == 0 ? e.message.substr(prefix.size()) : e.message;
  return Error::make(describe(), line_label(offset), e.code, problem, e.detail_code);
}

Status GpioBank::ensure_open()
{
  if (lines_) {
    return {};
  }
  auto now = clock_.now();
  if (now < next_attempt_) {
    return Error::make(describe(), "", ErrorCode::disconnected, "chip not open (waiting to retry)");
  }
  auto opened = opener_(spec_);
  if (!opened) {
    state_ = ConnectionState::reconnecting;
    next_attempt_ = now + backoff_;
    backoff_ = std::min(backoff_ * 2, spec_.reconnect_max);
    Error e = opened.error();
    e.code = ErrorCode::disconnected;
    return e;
  }
  lines_ = std::move(opened).value();
  for (auto& [offset, line] : bank_) {
    // Outputs start off (physically: high for active-low relays).
    Status s = line.output ? lines_->request_output(offset, line.active_low) : lines_->request_input(offset);
    if (!s) {
      return line_error(offset, s.error());
    }
    line.debouncer = Debouncer(spec_.debounce);
    line.logical.reset();
  }
  state_ = ConnectionState::connected;
  backoff_ = spec_.reconnect_min;
  return {};
}

Status GpioBank::refresh()
{
  if (auto s = ensure_open(); !s) {
    return s;
  }
  auto now = clock_.now();
  for (auto& [offset, line] : bank_) {
    auto level = lines_->get_level(offset);
    if (!level) {
      return line_error(offset, level.error());
    }
    bool logical = *level != line.active_low;
    line.logical = line.output ? logical : line.debouncer.update(logical, now);
  }
  return {};
}

Result<bool> GpioBank::value(int offset) const
{
  auto it = bank_.find(offset);
  if (it == bank_.end() || !it->second.logical) {
    return Error::make(describe(), line_label(offset), ErrorCode::disconnected, "no reading (not refreshed)");
  }
  return *it->second.logical;
}

Status GpioBank::set(int offset, bool on)
{
  if (auto s = ensure_open(); !s) {
    return s;
  }
  auto it = bank_.find(offset);
  if (it == bank_.end() || !it->second.output) {
    return Error::make(describe(), line_label(offset), ErrorCode::invalid_argument, "not an output line");
  }
  if (auto s = lines_->set_level(offset, on != it->second.active_low); !s) {
    return line_error(offset, s.error());
  }
  return {};
}

namespace detail {

namespace {

class GpioDevice final : public Device {
 public:
  GpioDevice(const DeviceSpec& spec, const base::Clock& clock, GpioOpener opener)
      : bank_(spec, clock, std::move(opener))
  {
  }
  [[nodiscard]] std::string describe() const override { return bank_.describe(); }
  void bind(const SignalBinding& b) override
  {
    std::string label(base::name_of(b.signal));
    if (is_output(b.signal)) {
      bank_.add_output(b.address, b.active_low, label);
    } else {
      bank_.add_input(b.address, b.active_low, label);
    }
  }
  Status refresh() override { return bank_.refresh(); }
  [[nodiscard]] Result<std::optional<double>> value(const SignalBinding& b) const override
  {
    auto v = bank_.value(b.address);
    if (!v) {
      return v.error();
    }
    return std::optional<double>(*v ? 1.0 : 0.0);
  }
  Status write(const SignalBinding& b, bool on) override { return bank_.set(b.address, on); }
  [[nodiscard]] ConnectionState connection() const override { return bank_.connection(); }

 private:
  GpioBank bank_;
};

}  // namespace

std::unique_ptr<Device> make_gpio_device(const DeviceSpec& spec, const base::Clock& clock,
                                         const GpioOpener& opener)
{
  return std::make_unique<GpioDevice>(spec, clock, opener ? opener : GpioOpener(open_gpiod_lines));
}

}  // namespace detail

}  // namespace thermoform::drivers
