#include "thermoform/drivers/device_config.hpp"

#include <fmt/format.h>

#include <functional>
#include <nlohmann/json.hpp>

namespace thermoform::drivers {

using nlohmann::json;

namespace {

using base::ObjectReader;

base::Duration millis(ObjectReader& r, std::string_view key, base::Duration fallback, int min_ms, int max_ms)
{
  const auto fallback_ms = std::chrono::duration_cast<std::chrono::milliseconds>(fallback).count();
  return std::chrono::milliseconds(r.integer_or(key, fallback_ms, {min_ms, max_ms}));
}

int integer(ObjectReader& r, std::string_view key, int fallback, int min, int max, std::string_view what = {})
{
  return static_cast<int>(r.integer_or(key, fallback, {min, max, what}));
}

DriverKind parse_driver(ObjectReader& r)
{
  const std::string name = r.string("driver");
  if (const auto kind = base::from_name<DriverKind>(name)) {
    return *kind;
  }
  r.fail("driver",
         fmt::format("unknown driver \"{}\" (mock, modbus_tcp, modbus_rtu, gpio, serial_clip_sensor)", name));
}

void parse_operator(ObjectReader& r, OperatorBehaviour& b)
{
  std::string mode = r.string_or("mode", "prompted");
  if (mode == "automatic") {
    b.mode = OperatorBehaviour::Mode::automatic;
  } else if (mode == "prompted") {
    b.mode = OperatorBehaviour::Mode::prompted;
  } else {
    r.fail("mode", fmt::format("\"{}\" is not automatic or prompted", mode));
  }
  b.reaction_seconds = r.number_or("reaction_seconds", b.reaction_seconds, {0, 3600});
  b.clip_speed_mm_per_s = r.number_or("clip_speed_mm_per_s", b.clip_speed_mm_per_s, {0.1, 10000});
  b.raised_mm = r.number_or("raised_mm", b.raised_mm, {0, 1000});
  b.load_seconds = r.number_or("load_seconds", b.load_seconds, {0, 3600});
  b.remove_seconds = r.number_or("remove_seconds", b.remove_seconds, {0, 3600});
  b.slowness = r.number_or("slowness", b.slowness, {0.01, 1000});
  b.min_heat_seconds = r.number_or("min_heat_seconds", b.min_heat_seconds, {0, 36000});
  b.never_comes = r.boolean_or("never_comes", b.never_comes);
  if (auto after = r.optional_number("disturb_after_seconds", {0, 36000})) {
    b.disturb_after_seconds = *after;
  }
  b.disturb_lift_mm = r.number_or("disturb_lift_mm", b.disturb_lift_mm, {0, 1000});
  b.disturb_hold_seconds = r.number_or("disturb_hold_seconds", b.disturb_hold_seconds, {0, 3600});
  r.finish();
}

void parse_former(ObjectReader& r, FormerParams& p)
{
  p.initial_clip_height_mm = r.number_or("initial_clip_height_mm", p.initial_clip_height_mm, {0, 1000});
  p.initial_container_present = r.boolean_or("initial_container_present", p.initial_container_present);
  p.has_sheet_temp_sensor = r.boolean_or("has_sheet_temp_sensor", p.has_sheet_temp_sensor);
  p.ambient_c = r.number_or("ambient_c", p.ambient_c, {-50, 100});
  p.heater_equilibrium_c = r.number_or("heater_equilibrium_c", p.heater_equilibrium_c, {-50, 1000});
  p.heating_time_constant_seconds =
      r.number_or("heating_time_constant_seconds", p.heating_time_constant_seconds, {0.001, 1e6});
  p.cooling_time_constant_seconds =
      r.number_or("cooling_time_constant_seconds", p.cooling_time_constant_seconds, {0.001, 1e6});
  p.vacuum_max_kpa = r.number_or("vacuum_max_kpa", p.vacuum_max_kpa, {0, 101.325});
  p.clip_travel_mm = r.number_or("clip_travel_mm", p.clip_travel_mm, {1, 1000});
  r.finish();
}

DeviceSpec parse_device(const std::string& name, ObjectReader r)
{
  DeviceSpec d;
  d.name = name;
  d.driver = parse_driver(r);
  bool networked = d.driver != DriverKind::gpio;
  if (networked) {
    d.reconnect_min = millis(r, "reconnect_min_ms", d.reconnect_min, 1, 600000);
    d.reconnect_max = millis(r, "reconnect_max_ms", d.reconnect_max, 1, 600000);
    if (d.reconnect_max < d.reconnect_min) {
      r.fail("reconnect_max_ms", "must not be below reconnect_min_ms");
    }
  }
  switch (d.driver) {
    case DriverKind::modbus_tcp:
      d.host = r.string("host");
      if (d.host.empty()) {
        r.fail("host", "must not be empty");
      }
      d.port = integer(r, "port", 502, 1, 65535, "a TCP port");
      [[fallthrough]];
    case DriverKind::modbus_rtu:
      if (d.driver == DriverKind::modbus_rtu) {
        d.serial_port = r.string("serial_port");
        d.baud = integer(r, "baud", 19200, 300, 4000000);
        std::string parity = r.string_or("parity", "N");
        if (parity != "N" && parity != "E" && parity != "O") {
          r.fail("parity", fmt::format("\"{}\" is not N, E or O", parity));
        }
        d.parity = parity[0];
        d.data_bits = integer(r, "data_bits", 8, 5, 8);
        d.stop_bits = integer(r, "stop_bits", 1, 1, 2);
      }
      d.unit_id = integer(r, "unit_id", 1, 1, 247, "a Modbus unit id");
      d.response_timeout = millis(r, "response_timeout_ms", d.response_timeout, 1, 60000);
      d.watchdog_timeout = millis(r, "watchdog_timeout_ms", d.watchdog_timeout, 0, 65535);
      break;
    case DriverKind::gpio:
      d.chip = r.string_or("chip", d.chip);
      d.debounce = millis(r, "debounce_ms", d.debounce, 0, 10000);
      break;
    case DriverKind::serial_clip_sensor:
      d.serial_port = r.string("serial_port");
      d.baud = integer(r, "baud", 115200, 300, 4000000);
      d.stale_after = millis(r, "stale_after_ms", d.stale_after, 1, 600000);
      break;
    case DriverKind::mock:
      d.watchdog_timeout = millis(r, "watchdog_timeout_ms", d.watchdog_timeout, 0, 65535);
      if (auto former = r.optional_object("former")) {
        parse_former(*former, d.former);
      }
      if (auto behaviour = r.optional_object("operator")) {
        parse_operator(*behaviour, d.operator_behaviour);
      }
      break;
  }
  r.finish();
  return d;
}

bool register_device(DriverKind k)
{
  return k == DriverKind::mock || k == DriverKind::modbus_tcp || k == DriverKind::modbus_rtu;
}

SignalBinding parse_binding(Signal signal, ObjectReader r, const DeviceConfig& config)
{
  SignalBinding b;
  b.signal = signal;
  if (!r.contains("device")) {
    r.fail("device", is_output(signal) ? "is required (an output without a device)" : "is required");
  }
  b.device = r.string("device");
  const DeviceSpec* dev = config.device(b.device);
  if (dev == nullptr) {
    r.fail("device", fmt::format("no device \"{}\" in devices", b.device));
  }
  std::vector<std::pair<std::string, BindingKind>> kinds;
  if (register_device(dev->driver)) {
    if (is_output(signal)) {
      kinds = {{"coil", BindingKind::coil}};
    } else if (is_analog(signal)) {
      kinds = {{"input_register", BindingKind::input_register}};
    } else {
      kinds = {{"discrete_input", BindingKind::discrete_input}};
    }
  } else if (dev->driver == DriverKind::gpio) {
    if (is_analog(signal)) {
      r.fail("device", fmt::format("an analog signal cannot be bound to gpio device \"{}\"", b.device));
    }
    kinds = {{"line", BindingKind::gpio_line}};
  } else {
    if (signal != Signal::clip_height_mm) {
      r.fail("device",
             fmt::format("serial_clip_sensor device \"{}\" can only serve clip_height_mm", b.device));
    }
    b.kind = BindingKind::serial_value;
  }
  for (const auto& [key, kind] : kinds) {
    if (!r.contains(key)) {
      r.fail(key, fmt::format("is required for a {} device", base::name_of(dev->driver)));
    }
    b.kind = kind;
    int max = kind == BindingKind::gpio_line ? 511 : 65535;
    b.address = integer(r, key, 0, 0, max,
                        kind == BindingKind::gpio_line ? "a GPIO line offset" : "a Modbus address");
  }
  if (b.kind == BindingKind::input_register) {
    b.scale = r.number_or("scale", 1.0, {-1e9, 1e9});
    b.offset = r.number_or("offset", 0.0, {-1e9, 1e9});
    b.is_signed = r.boolean_or("signed", false);
    if (auto absent = r.optional_integer("absent_value", {0, 65535})) {
      b.absent_value = static_cast<int>(*absent);
    }
  }
  if (b.kind == BindingKind::gpio_line) {
    b.active_low = r.boolean_or("active_low", false);
  }
  r.finish();
  return b;
}

}  // namespace

const SignalBinding* DeviceConfig::binding(Signal signal) const
{
  for (const auto& b : signals) {
    if (b.signal == signal) {
      return &b;
    }
  }
  return nullptr;
}

const DeviceSpec* DeviceConfig::device(const std::string& device_name) const
{
  for (const auto& d : devices) {
    if (d.name == device_name) {
      return &d;
    }
  }
  return nullptr;
}

namespace {

/// base's strict parse, saying which mistake a key twice under "signals" is.
json parse_strictly(const std::function<json()>& parse)
{
  try {
    return parse();
  } catch (const base::JsonError& e) {
    const bool signal_key = e.field().starts_with("signals.") && e.field().find('.', 8) == std::string::npos;
    if (e.problem() == "appears twice" && signal_key) {
      throw base::JsonError(e.source(), e.field(), "appears twice (a signal bound twice)");
    }
    throw;
  }
}

DeviceConfig read_device_config(const json& j, const std::string& source)
{
  ObjectReader top(j, source);
  DeviceConfig config;
  config.source = source;
  config.name = top.string_or("name", "");
  if (auto c = top.optional_object("clip")) {
    config.clip.down_max_mm = c->number_or("down_max_mm", config.clip.down_max_mm, {0, 1000});
    config.clip.raised_min_mm = c->number_or("raised_min_mm", config.clip.raised_min_mm, {0, 1000});
    config.clip.travel_mm = c->number_or("travel_mm", config.clip.travel_mm, {1, 1000});
    if (config.clip.raised_min_mm <= config.clip.down_max_mm) {
      c->fail("raised_min_mm", "must be above clip.down_max_mm");
    }
    c->finish();
  }
  {
    ObjectReader devices = top.object("devices");
    if (devices.entries().empty()) {
      devices.fail("must be a non-empty object");
    }
    for (const auto& [name, dj] : devices.entries().items()) {
      config.devices.push_back(parse_device(name, ObjectReader(dj, source, devices.field(name))));
    }
  }
  ObjectReader signals = top.object("signals");
  for (const auto& [name, sj] : signals.entries().items()) {
    auto signal = base::from_name<Signal>(name);
    if (!signal) {
      signals.fail(name,
                   "unknown signal (heater, pump, clip_height_mm, container_present, estop, sheet_temp_c, "
                   "vacuum_kpa)");
    }
    SignalBinding b = parse_binding(*signal, ObjectReader(sj, source, signals.field(name)), config);
    for (const auto& other : config.signals) {
      bool same_space = other.device == b.device && other.address == b.address && other.kind == b.kind &&
                        b.kind != BindingKind::serial_value;
      if (same_space) {
        signals.fail(name, fmt::format("{} address {} on device \"{}\" is already bound to {}",
                                       b.kind == BindingKind::gpio_line ? "line" : "register-map", b.address,
                                       b.device, base::name_of(other.signal)));
      }
    }
    config.signals.push_back(b);
  }
  for (Signal s : all_signals) {
    if (is_required(s) && config.binding(s) == nullptr) {
      signals.fail(fmt::format("{} is required but not bound", base::name_of(s)));
    }
  }
  bool has_mock = false;
  for (const auto& d : config.devices) {
    has_mock |= d.driver == DriverKind::mock;
  }
  if (has_mock && config.devices.size() > 1) {
    top.fail("devices", "a mock device must be the machine's only device");
  }
  top.finish();
  return config;
}

}  // namespace

DeviceConfig parse_device_config(const std::string& json_text, const std::string& source)
{
  return read_device_config(parse_strictly([&] { return base::parse_json_text(json_text, source); }), source);
}

DeviceConfig load_device_config(const std::filesystem::path& path)
{
  return read_device_config(parse_strictly([&] { return base::read_json_file(path); }), path.string());
}

}  // namespace thermoform::drivers
