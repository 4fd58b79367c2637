#include "thermoform/drivers/device_config.hpp"

#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <vector>

namespace thermoform::drivers {

using nlohmann::json;

namespace {

/// Reads one JSON object, remembering which keys were used so unknown keys can be reported.
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string path, const std::string& source)
      : j_(j), path_(std::move(path)), source_(source)
  {
    if (!j_.is_object()) {
      fail_at(path_, "must be an object");
    }
  }

  [[noreturn]] void fail_at(const std::string& field, const std::string& problem) const
  {
    throw ConfigError(fmt::format("{}: {}: {}", source_, field.empty() ? "(top level)" : field, problem));
  }
  [[nodiscard]] std::string field(const std::string& key) const
  {
    return path_.empty() ? key : path_ + "." + key;
  }
  [[nodiscard]] bool contains(const std::string& key) const { return j_.contains(key); }
  const json& at(const std::string& key)
  {
    used_.insert(key);
    return j_.at(key);
  }
  std::string string(const std::string& key, std::optional<std::string> fallback = std::nullopt)
  {
    if (!contains(key)) {
      if (!fallback) {
        fail_at(field(key), "is required");
      }
      return *fallback;
    }
    const json& v = at(key);
    if (!v.is_string()) {
      fail_at(field(key), "must be a string");
    }
    return v.get<std::string>();
  }
  double number(const std::string& key, double fallback, double min, double max)
  {
    if (!contains(key)) {
      return fallback;
    }
    const json& v = at(key);
    if (!v.is_number()) {
      fail_at(field(key), "must be a number");
    }
    double d = v.get<double>();
    if (d < min || d > max) {
      fail_at(field(key), fmt::format("{} is out of range ({}..{})", d, min, max));
    }
    return d;
  }
  int integer(const std::string& key, int fallback, int min, int max, const char* what = nullptr)
  {
    if (!contains(key)) {
      return fallback;
    }
    const json& v = at(key);
    if (!v.is_number_integer()) {
      fail_at(field(key), "must be an integer");
    }
    auto i = v.get<long long>();
    if (i < min || i > max) {
      fail_at(field(key), what != nullptr ? fmt::format("{} is not {} ({}..{})", i, what, min, max)
                                          : fmt::format("{} is out of range ({}..{})", i, min, max));
    }
    return static_cast<int>(i);
  }
  bool boolean(const std::string& key, bool fallback)
  {
    if (!contains(key)) {
      return fallback;
    }
    const json& v = at(key);
    if (!v.is_boolean()) {
      fail_at(field(key), "must be true or false");
    }
    return v.get<bool>();
  }
  base::Duration millis(const std::string& key, base::Duration fallback, int min_ms, int max_ms)
  {
    auto fb = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(fallback).count());
    return std::chrono::milliseconds(integer(key, fb, min_ms, max_ms));
  }
  /// Fails on the first key not read.
  void finish() const
  {
    for (const auto& [key, value] : j_.items()) {
      if (used_.count(key) == 0) {
        fail_at(field(key), "unknown key");
      }
    }
  }

 private:
  const json& j_;
  std::string path_;
  const std::string& source_;
  std::set<std::string> used_;
};

DriverKind parse_driver(ObjectReader& r)
{
  std::string name = r.string("driver");
  for (auto k : {DriverKind::mock, DriverKind::modbus_tcp, DriverKind::modbus_rtu, DriverKind::gpio,
                 DriverKind::serial_clip_sensor}) {
    if (name == base::name_of(k)) {
      return k;
    }
  }
  r.fail_at(
      r.field("driver"),
      fmt::format("unknown driver \"{}\" (mock, modbus_tcp, modbus_rtu, gpio, serial_clip_sensor)", name));
}

void parse_operator(ObjectReader& r, OperatorBehaviour& b)
{
  std::string mode = r.string("mode", "prompted");
  if (mode == "automatic") {
    b.mode = OperatorBehaviour::Mode::automatic;
  } else if (mode == "prompted") {
    b.mode = OperatorBehaviour::Mode::prompted;
  } else {
    r.fail_at(r.field("mode"), fmt::format("\"{}\" is not automatic or prompted", mode));
  }
  b.reaction_seconds = r.number("reaction_seconds", b.reaction_seconds, 0, 3600);
  b.clip_speed_mm_per_s = r.number("clip_speed_mm_per_s", b.clip_speed_mm_per_s, 0.1, 10000);
  b.raised_mm = r.number("raised_mm", b.raised_mm, 0, 1000);
  b.load_seconds = r.number("load_seconds", b.load_seconds, 0, 3600);
  b.remove_seconds = r.number("remove_seconds", b.remove_seconds, 0, 3600);
  b.slowness = r.number("slowness", b.slowness, 0.01, 1000);
  b.min_heat_seconds = r.number("min_heat_seconds", b.min_heat_seconds, 0, 36000);
  b.never_comes = r.boolean("never_comes", b.never_comes);
  if (r.contains("disturb_after_seconds")) {
    b.disturb_after_seconds = r.number("disturb_after_seconds", 0, 0, 36000);
  }
  b.disturb_lift_mm = r.number("disturb_lift_mm", b.disturb_lift_mm, 0, 1000);
  b.disturb_hold_seconds = r.number("disturb_hold_seconds", b.disturb_hold_seconds, 0, 3600);
  r.finish();
}

void parse_former(ObjectReader& r, FormerParams& p)
{
  p.initial_clip_height_mm = r.number("initial_clip_height_mm", p.initial_clip_height_mm, 0, 1000);
  p.initial_container_present = r.boolean("initial_container_present", p.initial_container_present);
  p.has_sheet_temp_sensor = r.boolean("has_sheet_temp_sensor", p.has_sheet_temp_sensor);
  p.ambient_c = r.number("ambient_c", p.ambient_c, -50, 100);
  p.heater_equilibrium_c = r.number("heater_equilibrium_c", p.heater_equilibrium_c, -50, 1000);
  p.heating_time_constant_seconds =
      r.number("heating_time_constant_seconds", p.heating_time_constant_seconds, 0.001, 1e6);
  p.cooling_time_constant_seconds =
      r.number("cooling_time_constant_seconds", p.cooling_time_constant_seconds, 0.001, 1e6);
  p.vacuum_max_kpa = r.number("vacuum_max_kpa", p.vacuum_max_kpa, 0, 101.325);
  p.clip_travel_mm = r.number("clip_travel_mm", p.clip_travel_mm, 1, 1000);
  r.finish();
}

DeviceSpec parse_device(const std::string& name, const json& j, const std::string& source)
{
  ObjectReader r(j, "devices." + name, source);
  DeviceSpec d;
  d.name = name;
  d.driver = parse_driver(r);
  bool networked = d.driver != DriverKind::gpio;
  if (networked) {
    d.reconnect_min = r.millis("reconnect_min_ms", d.reconnect_min, 1, 600000);
    d.reconnect_max = r.millis("reconnect_max_ms", d.reconnect_max, 1, 600000);
    if (d.reconnect_max < d.reconnect_min) {
      r.fail_at(r.field("reconnect_max_ms"), "must not be below reconnect_min_ms");
    }
  }
  switch (d.driver) {
    case DriverKind::modbus_tcp:
      d.host = r.string("host");
      if (d.host.empty()) {
        r.fail_at(r.field("host"), "must not be empty");
      }
      d.port = r.integer("port", 502, 1, 65535, "a TCP port");
      [[fallthrough]];
    case DriverKind::modbus_rtu:
      if (d.driver == DriverKind::modbus_rtu) {
        d.serial_port = r.string("serial_port");
        d.baud = r.integer("baud", 19200, 300, 4000000);
        std::string parity = r.string("parity", "N");
        if (parity != "N" && parity != "E" && parity != "O") {
          r.fail_at(r.field("parity"), fmt::format("\"{}\" is not N, E or O", parity));
        }
        d.parity = parity[0];
        d.data_bits = r.integer("data_bits", 8, 5, 8);
        d.stop_bits = r.integer("stop_bits", 1, 1, 2);
      }
      d.unit_id = r.integer("unit_id", 1, 1, 247, "a Modbus unit id");
      d.response_timeout = r.millis("response_timeout_ms", d.response_timeout, 1, 60000);
      d.watchdog_timeout = r.millis("watchdog_timeout_ms", d.watchdog_timeout, 0, 65535);
      break;
    case DriverKind::gpio:
      d.chip = r.string("chip", d.chip);
      d.debounce = r.millis("debounce_ms", d.debounce, 0, 10000);
      break;
    case DriverKind::serial_clip_sensor:
      d.serial_port = r.string("serial_port");
      d.baud = r.integer("baud", 115200, 300, 4000000);
      d.stale_after = r.millis("stale_after_ms", d.stale_after, 1, 600000);
      break;
    case DriverKind::mock:
      d.watchdog_timeout = r.millis("watchdog_timeout_ms", d.watchdog_timeout, 0, 65535);
      if (r.contains("former")) {
        ObjectReader f(r.at("former"), r.field("former"), source);
        parse_former(f, d.former);
      }
      if (r.contains("operator")) {
        ObjectReader o(r.at("operator"), r.field("operator"), source);
        parse_operator(o, d.operator_behaviour);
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

SignalBinding parse_binding(Signal signal, const json& j, const DeviceConfig& config,
                            const std::string& source)
{
  std::string name(base::name_of(signal));
  ObjectReader r(j, "signals." + name, source);
  SignalBinding b;
  b.signal = signal;
  if (!r.contains("device")) {
    r.fail_at(r.field("device"),
              is_output(signal) ? "is required (an output without a device)" : "is required");
  }
  b.device = r.string("device");
  const DeviceSpec* dev = config.device(b.device);
  if (dev == nullptr) {
    r.fail_at(r.field("device"), fmt::format("no device \"{}\" in devices", b.device));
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
      r.fail_at(r.field("device"),
                fmt::format("an analog signal cannot be bound to gpio device \"{}\"", b.device));
    }
    kinds = {{"line", BindingKind::gpio_line}};
  } else {
    if (signal != Signal::clip_height_mm) {
      r.fail_at(r.field("device"),
                fmt::format("serial_clip_sensor device \"{}\" can only serve clip_height_mm", b.device));
    }
    b.kind = BindingKind::serial_value;
  }
  for (const auto& [key, kind] : kinds) {
    if (!r.contains(key)) {
      r.fail_at(r.field(key), fmt::format("is required for a {} device", base::name_of(dev->driver)));
    }
    b.kind = kind;
    int max = kind == BindingKind::gpio_line ? 511 : 65535;
    b.address =
        r.integer(key, 0, 0, max, kind == BindingKind::gpio_line ? "a GPIO line offset" : "a Modbus address");
  }
  if (b.kind == BindingKind::input_register) {
    b.scale = r.number("scale", 1.0, -1e9, 1e9);
    b.offset = r.number("offset", 0.0, -1e9, 1e9);
    b.is_signed = r.boolean("signed", false);
    if (r.contains("absent_value")) {
      b.absent_value = r.integer("absent_value", 0, 0, 65535);
    }
  }
  if (b.kind == BindingKind::gpio_line) {
    b.active_low = r.boolean("active_low", false);
  }
  r.finish();
  return b;
}

/// nlohmann::json keeps the last of duplicate keys silently; a signal bound twice must be an error.
void reject_duplicate_keys(const std::string& text, const std::string& source)
{
  struct Frame {
    std::set<std::string> keys;
    std::string current;
  };
  std::vector<Frame> frames;
  json::parser_callback_t cb = [&](int /*depth*/, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::object_start) {
      frames.emplace_back();
    } else if (event == json::parse_event_t::object_end && !frames.empty()) {
      frames.pop_back();
    } else if (event == json::parse_event_t::key && !frames.empty()) {
      auto key = parsed.get<std::string>();
      if (!frames.back().keys.insert(key).second) {
        std::string where;
        for (std::size_t i = 0; i + 1 < frames.size(); ++i) {
          where += frames[i].current + ".";
        }
        throw ConfigError(fmt::format("{}: {}{}: appears twice{}", source, where, key,
                                      where == "signals." ? " (a signal bound twice)" : ""));
      }
      frames.back().current = key;
    }
    return true;
  };
  json ignored = json::parse(text, cb, /*allow_exceptions=*/false);
  (void)ignored;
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

DeviceConfig parse_device_config(const std::string& json_text, const std::string& source)
{
  json j;
  try {
    j = json::parse(json_text);
  } catch (const json::parse_error& e) {
    throw ConfigError(fmt::format("{}: not valid JSON (byte {}): {}", source, e.byte, e.what()));
  }
  reject_duplicate_keys(json_text, source);
  ObjectReader top(j, "", source);
  DeviceConfig config;
  config.source = source;
  config.name = top.string("name", "");
  if (top.contains("clip")) {
    ObjectReader c(top.at("clip"), "clip", source);
    config.clip.down_max_mm = c.number("down_max_mm", config.clip.down_max_mm, 0, 1000);
    config.clip.raised_min_mm = c.number("raised_min_mm", config.clip.raised_min_mm, 0, 1000);
    config.clip.travel_mm = c.number("travel_mm", config.clip.travel_mm, 1, 1000);
    if (config.clip.raised_min_mm <= config.clip.down_max_mm) {
      c.fail_at("clip.raised_min_mm", "must be above clip.down_max_mm");
    }
    c.finish();
  }
  if (!top.contains("devices")) {
    top.fail_at("devices", "is required");
  }
  {
    const json& devices = top.at("devices");
    if (!devices.is_object() || devices.empty()) {
      top.fail_at("devices", "must be a non-empty object");
    }
    for (const auto& [name, dj] : devices.items()) {
      config.devices.push_back(parse_device(name, dj, source));
    }
  }
  if (!top.contains("signals")) {
    top.fail_at("signals", "is required");
  }
  const json& signals = top.at("signals");
  if (!signals.is_object()) {
    top.fail_at("signals", "must be an object");
  }
  for (const auto& [name, sj] : signals.items()) {
    auto signal = base::from_name<Signal>(name);
    if (!signal) {
      top.fail_at("signals." + name,
                  "unknown signal (heater, pump, clip_height_mm, container_present, estop, sheet_temp_c, "
                  "vacuum_kpa)");
    }
    SignalBinding b = parse_binding(*signal, sj, config, source);
    for (const auto& other : config.signals) {
      bool same_space = other.device == b.device && other.address == b.address && other.kind == b.kind &&
                        b.kind != BindingKind::serial_value;
      if (same_space) {
        top.fail_at("signals." + name, fmt::format("{} address {} on device \"{}\" is already bound to {}",
                                                   b.kind == BindingKind::gpio_line ? "line" : "register-map",
                                                   b.address, b.device, base::name_of(other.signal)));
      }
    }
    config.signals.push_back(b);
  }
  for (Signal s : all_signals) {
    if (is_required(s) && config.binding(s) == nullptr) {
      top.fail_at("signals", fmt::format("{} is required but not bound", base::name_of(s)));
    }
  }
  bool has_mock = false;
  for (const auto& d : config.devices) {
    has_mock |= d.driver == DriverKind::mock;
  }
  if (has_mock && config.devices.size() > 1) {
    top.fail_at("devices", "a mock device must be the machine's only device");
  }
  top.finish();
  return config;
}

DeviceConfig load_device_config(const std::filesystem::path& path)
{
  std::ifstream in(path);
  if (!in) {
    throw ConfigError(fmt::format("{}: cannot open", path.string()));
  }
  std::stringstream text;
  text << in.rdbuf();
  return parse_device_config(text.str(), path.string());
}

}  // namespace thermoform::drivers
