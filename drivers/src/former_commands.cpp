#include <fmt/format.h>

#include <sstream>

#include "thermoform/drivers/simulated_former.hpp"

namespace thermoform::drivers {

namespace {

std::optional<bool> on_off(const std::string& word, bool fallback_if_empty)
{
  if (word.empty()) {
    return fallback_if_empty;
  }
  if (word == "on" || word == "1" || word == "true") {
    return true;
  }
  if (word == "off" || word == "0" || word == "false") {
    return false;
  }
  return std::nullopt;
}

}  // namespace

std::string former_state_json(const FormerState& s)
{
  return fmt::format(
      R"({{"heater":{},"pump":{},"heater_relay":{},"clip_height_mm":{:.1f},"container_present":{},)"
      R"("estop":{},"sheet_temp_c":{:.1f},"vacuum_kpa":{:.1f},"heater_pulse_s":{:.3f},"status":{},)"
      R"("watchdog_timeout_ms":{},"pulse_limit_s":{:.1f},"operator_busy":{}}})",
      s.heater_commanded, s.pump_commanded, s.heater_relay, s.clip_height_mm, s.container_present,
      s.estop_pressed, s.sheet_temp_c, s.vacuum_kpa, s.heater_pulse_seconds, s.status_bits,
      std::chrono::duration_cast<std::chrono::milliseconds>(s.watchdog_timeout).count(),
      base::to_seconds(s.pulse_limit), s.operator_busy);
}

std::optional<std::string> apply_former_command(SimulatedFormer& former, const std::string& line)
{
  std::istringstream in(line);
  std::string cmd, arg, extra;
  in >> cmd >> arg >> extra;
  if (!extra.empty()) {
    return fmt::format("error: {}: too many arguments", cmd);
  }
  auto flag = [&](auto apply) -> std::string {
    auto v = on_off(arg, true);
    if (!v) {
      return fmt::format("error: {}: expected on or off, got \"{}\"", cmd, arg);
    }
    apply(*v);
    return "ok";
  };
  if (cmd == "estop") {
    if (arg.empty()) {
      return "error: estop: expected on or off";
    }
    return flag([&](bool v) { former.set_estop(v); });
  }
  if (cmd == "stick-heater") {
    return flag([&](bool v) { former.set_heater_stuck(v); });
  }
  if (cmd == "freeze-clip") {
    return flag([&](bool v) { former.set_clip_frozen(v); });
  }
  if (cmd == "jump-clip") {
    try {
      std::size_t used = 0;
      double mm = std::stod(arg, &used);
      if (used != arg.size()) {
        throw std::invalid_argument(arg);
      }
      former.jump_clip(mm);
      return "ok";
    } catch (const std::exception&) {
      return fmt::format("error: jump-clip: \"{}\" is not a height in mm", arg);
    }
  }
  if (cmd == "exception") {
    int code = -1;
    try {
      code = std::stoi(arg);
    } catch (const std::exception&) {
    }
    if (code < 0 || code > 11) {
      return fmt::format("error: exception: \"{}\" is not a Modbus exception code (1..11, 0 = off)", arg);
    }
    former.inject_exception(code);
    return "ok";
  }
  if (cmd == "container") {
    if (arg != "in" && arg != "out") {
      return "error: container: expected in or out";
    }
    former.set_container_present(arg == "in");
    return "ok";
  }
  if (cmd == "operator") {
    auto action = base::from_name<OperatorAction>(arg);
    if (!action) {
      return fmt::format(
          "error: operator: unknown action \"{}\" (prepare_heating, raise_clip_load_container_lower_clip, "
          "remove_part)",
          arg);
    }
    former.machine_operator().request(*action);
    return "ok";
  }
  if (cmd == "state") {
    return former_state_json(former.state());
  }
  return std::nullopt;
}

}  // namespace thermoform::drivers
