#include "bound_machine.hpp"

#include <fmt/format.h>

namespace thermoform::drivers::detail {

BoundMachine::BoundMachine(const DeviceConfig& config, std::map<std::string, std::unique_ptr<Device>> devices,
                           const base::Clock& clock)
    : config_(config), devices_(std::move(devices)), clock_(clock)
{
  for (const auto& b : config_.signals) {
    devices_.at(b.device)->bind(b);
  }
}

Result<std::optional<double>> BoundMachine::read(Signal signal) const
{
  const SignalBinding* b = config_.binding(signal);
  if (b == nullptr) {
    return std::optional<double>();
  }
  return devices_.at(b->device)->value(*b);
}

void BoundMachine::set_scan_interrupt(const std::atomic<bool>* flag)
{
  interrupt_ = flag;
  for (auto& [name, dev] : devices_) {
    dev->set_scan_interrupt(flag);
  }
}

Result<InputSnapshot> BoundMachine::scan()
{
  // Every device is refreshed even if an earlier one failed, so all watchdogs stay fed; only the
  // interrupt stops the round (the e-stop behind it drives everything off next).
  std::optional<Error> first;
  bool first_device = true;
  for (auto& [name, dev] : devices_) {
    if (!first_device && interrupt_ != nullptr && interrupt_->load()) {
      return Error::make(dev->describe(), "", ErrorCode::interrupted,
                         "scan given up between two devices: a more urgent request is waiting");
    }
    first_device = false;
    auto s = dev->refresh();
    if (!s && s.error().code == ErrorCode::interrupted) {
      return s.error();
    }
    if (!s && !first) {
      first = s.error();
    }
  }
  if (first) {
    return *first;
  }
  InputSnapshot snap;
  snap.at = clock_.now();
  auto required = [&](Signal s) -> Result<double> {
    auto v = read(s);
    if (!v) {
      return v.error();
    }
    if (!v->has_value()) {
      return Error::make(device_of(s).describe(), address_label(*config_.binding(s)), ErrorCode::bad_reply,
                         "the device reports no sensor for a required signal");
    }
    return **v;
  };
  Result<double> clip = required(Signal::clip_height_mm), container = required(Signal::container_present),
                 estop = required(Signal::estop), heater = required(Signal::heater),
                 pump = required(Signal::pump);
  for (const Result<double>* r : {&clip, &container, &estop, &heater, &pump}) {
    if (!*r) {
      return r->error();
    }
  }
  snap.clip_height_mm = *clip;
  snap.container_present = *container != 0.0;
  snap.estop_pressed = *estop != 0.0;
  snap.heater_on = *heater != 0.0;
  snap.pump_on = *pump != 0.0;
  for (auto [signal, out] : {std::pair{Signal::sheet_temp_c, &snap.sheet_temp_c},
                             std::pair{Signal::vacuum_kpa, &snap.vacuum_kpa}}) {
    auto v = read(signal);
    if (!v) {
      return v.error();
    }
    *out = *v;
  }
  Device& heater_dev = device_of(Signal::heater);
  if (auto safety = heater_dev.safety()) {
    snap.heater_pulse_seconds = safety->heater_pulse_seconds;
    snap.watchdog_tripped = safety->watchdog_tripped;
    snap.pulse_limit_reached = safety->pulse_limit_reached;
  } else {
    snap.heater_pulse_seconds = heater_commanded_ ? base::to_seconds(snap.at - pulse_start_) : 0.0;
    if (heater_commanded_ && host_pulse_limit_ && host_pulse_limit_->count() > 0 &&
        snap.at - pulse_start_ >= *host_pulse_limit_) {
      host_pulse_limit_reached_ = true;
      heater_commanded_ = false;
      if (auto s = heater_dev.write(*config_.binding(Signal::heater), false); !s) {
        return s.error();
      }
      snap.heater_on = false;
    }
    snap.pulse_limit_reached = host_pulse_limit_reached_;
  }
  last_ = snap;
  // A relay that is on although commanded off is the one failure the host must never miss. The off
  // may also have been lost (written as the connection dropped): write it again, every scan, so only a
  // relay that is really stuck keeps reading on.
  for (auto [signal, commanded, readback] : {std::tuple{Signal::heater, heater_commanded_, snap.heater_on},
                                             std::tuple{Signal::pump, pump_commanded_, snap.pump_on}}) {
    if (readback && !commanded) {
      (void)device_of(signal).write(*config_.binding(signal), false);
      return Error::make(device_of(signal).describe(), address_label(*config_.binding(signal)),
                         ErrorCode::output_mismatch, "commanded off but reads back on (stuck relay?)");
    }
  }
  return snap;
}

Status BoundMachine::set_output(Signal signal, bool on)
{
  const SignalBinding* b = config_.binding(signal);
  Device& dev = device_of(signal);
  if (signal == Signal::heater && on && host_pulse_limit_reached_) {
    return Error::make(dev.describe(), address_label(*b), ErrorCode::device_exception,
                       "refused: heater pulse limit reached (clear_latched_faults first)");
  }
  auto s = dev.write(*b, on);
  bool& commanded = signal == Signal::heater ? heater_commanded_ : pump_commanded_;
  if (!s) {
    if (!on) {
      commanded = false;  // the intent is off whatever happened; a stuck relay shows in the next scan
    }
    Error e = s.error();
    if (e.code == ErrorCode::device_exception && e.detail_code == 4 && on) {
      const char* why = last_.estop_pressed         ? "e-stop pressed"
                        : last_.watchdog_tripped    ? "watchdog tripped"
                        : last_.pulse_limit_reached ? "pulse limit reached"
                                                    : "";
      if (*why != '\0') {
        e.message += fmt::format(" (outputs latched off: {}; clear_latched_faults first)", why);
      }
    }
    return e;
  }
  if (signal == Signal::heater && on && !heater_commanded_) {
    pulse_start_ = clock_.now();
  }
  commanded = on;
  return {};
}

Status BoundMachine::arm_heater_pulse_limit(base::Duration limit)
{
  Device& dev = device_of(Signal::heater);
  if (limit.count() < 0) {
    return Error::make(dev.describe(), "", ErrorCode::invalid_argument, "negative heater pulse limit");
  }
  if (!dev.safety() && !has_device_safety()) {
    // No timed output on this device: keep the limit on the host, and say so.
    host_pulse_limit_ = limit;
    return Error::make(dev.describe(), address_label(*config_.binding(Signal::heater)),
                       ErrorCode::unsupported,
                       "no device-side pulse limit; enforced by the host in scan() only");
  }
  return dev.arm_pulse_limit(limit);
}

Status BoundMachine::clear_latched_faults()
{
  host_pulse_limit_reached_ = false;
  std::optional<Error> first;
  for (auto& [name, dev] : devices_) {
    if (auto s = dev->clear_latches(); !s && !first) {
      first = s.error();
    }
  }
  if (first) {
    return *first;
  }
  return {};
}

Status BoundMachine::all_off()
{
  heater_commanded_ = false;
  pump_commanded_ = false;
  auto heater = device_of(Signal::heater).write(*config_.binding(Signal::heater), false);
  auto pump = device_of(Signal::pump).write(*config_.binding(Signal::pump), false);
  return !heater ? heater : pump;
}

ConnectionState BoundMachine::connection() const
{
  bool any_reconnecting = false, any_disconnected = false;
  for (const auto& [name, dev] : devices_) {
    auto c = dev->connection();
    any_reconnecting |= c == ConnectionState::reconnecting;
    any_disconnected |= c == ConnectionState::disconnected;
  }
  return any_reconnecting   ? ConnectionState::reconnecting
         : any_disconnected ? ConnectionState::disconnected
                            : ConnectionState::connected;
}

std::string BoundMachine::describe() const
{
  std::string s = config_.name.empty() ? std::string("machine") : config_.name;
  const char* sep = ": ";
  for (const auto& [name, dev] : devices_) {
    s += sep + dev->describe();
    sep = ", ";
  }
  return s;
}

bool BoundMachine::has_device_safety() const
{
  const SignalBinding* b = config_.binding(Signal::heater);
  const DeviceSpec* spec = config_.device(b->device);
  return spec->driver == DriverKind::mock || spec->driver == DriverKind::modbus_tcp ||
         spec->driver == DriverKind::modbus_rtu;
}

}  // namespace thermoform::drivers::detail
