#include "thermoform/drivers/simulated_former.hpp"

#include <algorithm>
#include <cmath>

#include "thermoform/drivers/modbus_map.hpp"

namespace thermoform::drivers {

namespace mm = modbus_map;

namespace {

constexpr int exception_illegal_address = 2;
constexpr int exception_illegal_value = 3;
constexpr int exception_device_failure = 4;

std::uint16_t to_word(double value, double per_unit)
{
  double raw = std::round(value * per_unit);
  return static_cast<std::uint16_t>(std::clamp(raw, 0.0, 65535.0));
}

std::uint16_t to_int16_word(double value, double per_unit)
{
  double raw = std::clamp(std::round(value * per_unit), -32767.0, 32767.0);
  return static_cast<std::uint16_t>(static_cast<std::int16_t>(raw));
}

bool in_range(int address, int count, int size)
{
  return count >= 1 && address >= 0 && address + count <= size;
}

}  // namespace

void SimulatedOperator::request(OperatorAction action)
{
  std::lock_guard lock(former_.mutex_);
  auto now = former_.clock_.now();
  former_.advance_locked(now);
  former_.plan_locked(action, now, false);
}

void SimulatedOperator::set_behaviour(const OperatorBehaviour& behaviour)
{
  std::lock_guard lock(former_.mutex_);
  former_.behaviour_ = behaviour;
}

OperatorBehaviour SimulatedOperator::behaviour() const
{
  std::lock_guard lock(former_.mutex_);
  return former_.behaviour_;
}

bool SimulatedOperator::busy() const
{
  std::lock_guard lock(former_.mutex_);
  former_.advance_locked(former_.clock_.now());
  return !former_.plan_.empty();
}

SimulatedFormer::SimulatedFormer(const base::Clock& clock, FormerParams params, OperatorBehaviour behaviour)
    : clock_(clock), params_(params), behaviour_(behaviour), operator_(*this)
{
  last_ = clock_.now();
  last_request_ = last_;
  clip_mm_ = std::clamp(params_.initial_clip_height_mm, 0.0, params_.clip_travel_mm);
  container_ = params_.initial_container_present;
  sheet_temp_c_ = params_.ambient_c;
}

void SimulatedFormer::set_event_sink(std::function<void(const FormerEvent&)> sink)
{
  std::lock_guard lock(mutex_);
  sink_ = std::move(sink);
}

void SimulatedFormer::emit_locked(base::TimePoint at, const char* kind, const std::string& name, double value,
                                  const std::string& detail)
{
  if (sink_) {
    sink_(FormerEvent{at, kind, name, value, detail});
  }
}

double SimulatedFormer::step_duration_locked(const Step& step) const
{
  switch (step.kind) {
    case Step::Kind::wait:
      return step.seconds * behaviour_.slowness;
    case Step::Kind::move_clip: {
      double speed = std::max(1e-6, behaviour_.clip_speed_mm_per_s / std::max(1e-6, behaviour_.slowness));
      return std::abs(step.target_mm - step_start_clip_mm_) / speed;
    }
    case Step::Kind::set_container:
    case Step::Kind::done:
      return 0.0;
  }
  return 0.0;
}

double SimulatedFormer::reported_clip_mm_locked() const
{
  return frozen_clip_mm_.value_or(clip_mm_);
}

void SimulatedFormer::plan_locked(OperatorAction action, base::TimePoint now, bool observed)
{
  const std::string name(base::name_of(action));
  if (behaviour_.never_comes) {
    emit_locked(now, "operator", name, 0, "ignored (never comes)");
    return;
  }
  emit_locked(now, "operator", name, 1, observed ? "observed" : "prompted");
  if (plan_.empty()) {
    step_started_ = now;
    step_start_clip_mm_ = clip_mm_;
  }
  auto wait = [&](double s) { plan_.push_back(Step{Step::Kind::wait, s, 0, false, name}); };
  auto move = [&](double mm) { plan_.push_back(Step{Step::Kind::move_clip, 0, mm, false, name}); };
  auto container = [&](bool present) {
    plan_.push_back(Step{Step::Kind::set_container, 0, 0, present, name});
  };
  double raised = std::min(behaviour_.raised_mm, params_.clip_travel_mm);
  wait(behaviour_.reaction_seconds);
  switch (action) {
    case OperatorAction::prepare_heating:
      // He only lifts the clip if a container is in the way.
      if (container_) {
        move(raised);
        wait(behaviour_.remove_seconds);
        container(false);
      }
      move(0.0);
      break;
    case OperatorAction::raise_clip_load_container_lower_clip:
      move(raised);
      wait(behaviour_.load_seconds);
      container(true);
      move(0.0);
      break;
    case OperatorAction::remove_part:
      move(raised);
      wait(behaviour_.remove_seconds);
      container(false);
      break;
  }
  plan_.push_back(Step{Step::Kind::done, 0, 0, false, name});
}

void SimulatedFormer::set_heater_locked(bool on, base::TimePoint at, const std::string& why)
{
  if (on == heater_commanded_) {
    return;
  }
  double pulse_seconds = heater_commanded_ ? base::to_seconds(at - pulse_start_) : 0.0;
  heater_commanded_ = on;
  emit_locked(at, "output", "heater", on ? 1 : 0, why);
  if (on) {
    pulse_start_ = at;
    if (behaviour_.disturb_after_seconds && !behaviour_.never_comes) {
      // Misbehaviour: the operator fiddles with the clip while the sheet heats.
      if (plan_.empty()) {
        step_started_ = at;
        step_start_clip_mm_ = clip_mm_;
      }
      plan_.push_back(Step{Step::Kind::wait, *behaviour_.disturb_after_seconds, 0, false, "disturb"});
      plan_.push_back(
          Step{Step::Kind::move_clip, 0, clip_mm_ + behaviour_.disturb_lift_mm, false, "disturb"});
      plan_.push_back(Step{Step::Kind::wait, behaviour_.disturb_hold_seconds, 0, false, "disturb"});
      plan_.push_back(Step{Step::Kind::move_clip, 0, clip_mm_, false, "disturb"});
      plan_.push_back(Step{Step::Kind::done, 0, 0, false, "disturb"});
    }
    return;
  }
  bool heating_done = pulse_seconds >= behaviour_.min_heat_seconds && clip_mm_ <= 2.0 && !container_;
  if (behaviour_.mode == OperatorBehaviour::Mode::automatic && heating_done) {
    plan_locked(OperatorAction::raise_clip_load_container_lower_clip, at, true);
  }
}

void SimulatedFormer::set_pump_locked(bool on, base::TimePoint at, const std::string& why)
{
  if (on == pump_commanded_) {
    return;
  }
  pump_commanded_ = on;
  emit_locked(at, "output", "pump", on ? 1 : 0, why);
  if (on) {
    pump_ran_with_container_ = container_;
    return;
  }
  if (behaviour_.mode == OperatorBehaviour::Mode::automatic && pump_ran_with_container_ && container_) {
    plan_locked(OperatorAction::remove_part, at, true);
  }
}

void SimulatedFormer::advance_continuous_locked(base::TimePoint from, base::TimePoint to)
{
  double dt = base::to_seconds(to - from);
  if (dt <= 0) {
    return;
  }
  bool heater_relay = heater_commanded_ || heater_stuck_;
  double temp_target = heater_relay ? params_.heater_equilibrium_c : params_.ambient_c;
  double tau = heater_relay ? params_.heating_time_constant_seconds : params_.cooling_time_constant_seconds;
  sheet_temp_c_ = temp_target + (sheet_temp_c_ - temp_target) * std::exp(-dt / std::max(1e-3, tau));
  bool sealed = pump_commanded_ && container_ && clip_mm_ <= 2.0;
  double vac_target = sealed ? params_.vacuum_max_kpa : 0.0;
  vacuum_kpa_ = vac_target + (vacuum_kpa_ - vac_target) *
                                 std::exp(-dt / std::max(1e-3, params_.vacuum_time_constant_seconds));
  if (!plan_.empty() && plan_.front().kind == Step::Kind::move_clip) {
    double total = step_duration_locked(plan_.front());
    double done = base::to_seconds(to - step_started_);
    double target = std::clamp(plan_.front().target_mm, 0.0, params_.clip_travel_mm);
    double frac = total <= 0 ? 1.0 : std::clamp(done / total, 0.0, 1.0);
    clip_mm_ = step_start_clip_mm_ + (target - step_start_clip_mm_) * frac;
  }
}

void SimulatedFormer::advance_locked(base::TimePoint now)
{
  while (true) {
    base::TimePoint next = base::TimePoint::max();
    enum class Ev { none, step, watchdog, pulse } ev = Ev::none;
    if (!plan_.empty()) {
      next = step_started_ + base::from_seconds(step_duration_locked(plan_.front()));
      ev = Ev::step;
    }
    if (watchdog_timeout_.count() > 0 && (status_ & mm::status_watchdog_tripped) == 0) {
      auto t = last_request_ + watchdog_timeout_;
      if (t < next) {
        next = t;
        ev = Ev::watchdog;
      }
    }
    if (heater_commanded_ && pulse_limit_.count() > 0) {
      auto t = pulse_start_ + pulse_limit_;
      if (t < next) {
        next = t;
        ev = Ev::pulse;
      }
    }
    if (ev == Ev::none || next > now) {
      break;
    }
    next = std::max(next, last_);
    advance_continuous_locked(last_, next);
    last_ = next;
    switch (ev) {
      case Ev::step: {
        Step step = plan_.front();
        plan_.pop_front();
        if (step.kind == Step::Kind::move_clip) {
          clip_mm_ = std::clamp(step.target_mm, 0.0, params_.clip_travel_mm);
          emit_locked(next, "input", "clip_height_mm", reported_clip_mm_locked(), step.label);
        } else if (step.kind == Step::Kind::set_container && container_ != step.present) {
          container_ = step.present;
          emit_locked(next, "input", "container_present", container_ ? 1 : 0, step.label);
        } else if (step.kind == Step::Kind::done) {
          emit_locked(next, "operator", step.label, 0, "done");
        }
        step_started_ = next;
        step_start_clip_mm_ = clip_mm_;
        break;
      }
      case Ev::watchdog:
        status_ |= mm::status_watchdog_tripped;
        emit_locked(next, "fault", "watchdog_tripped", 1, "host silent");
        set_heater_locked(false, next, "watchdog");
        set_pump_locked(false, next, "watchdog");
        break;
      case Ev::pulse:
        status_ |= mm::status_pulse_limit_reached;
        emit_locked(next, "fault", "pulse_limit_reached", base::to_seconds(pulse_limit_), "");
        set_heater_locked(false, next, "pulse_limit");
        break;
      case Ev::none:
        break;
    }
  }
  if (now > last_) {
    advance_continuous_locked(last_, now);
    last_ = now;
  }
}

void SimulatedFormer::host_request_locked(base::TimePoint now)
{
  advance_locked(now);
  last_request_ = now;
}

void SimulatedFormer::tick()
{
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now());
}

int SimulatedFormer::read_coils(int address, int count, std::uint8_t* bits)
{
  std::lock_guard lock(mutex_);
  host_request_locked(clock_.now());
  if (injected_exception_ != 0) {
    return injected_exception_;
  }
  if (!in_range(address, count, mm::coil_count)) {
    return exception_illegal_address;
  }
  for (int i = 0; i < count; ++i) {
    int a = address + i;
    bits[i] = a == mm::coil_heater ? (heater_commanded_ || heater_stuck_) : pump_commanded_;
  }
  return 0;
}

int SimulatedFormer::read_discrete_inputs(int address, int count, std::uint8_t* bits)
{
  std::lock_guard lock(mutex_);
  host_request_locked(clock_.now());
  if (injected_exception_ != 0) {
    return injected_exception_;
  }
  if (!in_range(address, count, mm::discrete_input_count)) {
    return exception_illegal_address;
  }
  for (int i = 0; i < count; ++i) {
    bits[i] = address + i == mm::input_estop_pressed ? estop_ : container_;
  }
  return 0;
}

int SimulatedFormer::read_input_registers(int address, int count, std::uint16_t* words)
{
  std::lock_guard lock(mutex_);
  auto now = clock_.now();
  host_request_locked(now);
  if (injected_exception_ != 0) {
    return injected_exception_;
  }
  if (!in_range(address, count, mm::input_register_count)) {
    return exception_illegal_address;
  }
  for (int i = 0; i < count; ++i) {
    switch (address + i) {
      case mm::register_clip_height:
        words[i] = to_word(reported_clip_mm_locked(), 10.0);
        break;
      case mm::register_heater_pulse:
        words[i] = heater_commanded_ ? to_word(base::to_seconds(now - pulse_start_), 10.0) : 0;
        break;
      case mm::register_status:
        words[i] = status_;
        break;
      case mm::register_sheet_temp:
        words[i] = params_.has_sheet_temp_sensor ? to_int16_word(sheet_temp_c_, 10.0) : mm::no_sensor;
        break;
      case mm::register_vacuum:
        words[i] = to_word(vacuum_kpa_, 10.0);
        break;
      default:
        words[i] = 0;
    }
  }
  return 0;
}

int SimulatedFormer::read_holding_registers(int address, int count, std::uint16_t* words)
{
  std::lock_guard lock(mutex_);
  host_request_locked(clock_.now());
  if (injected_exception_ != 0) {
    return injected_exception_;
  }
  if (!in_range(address, count, mm::holding_register_count)) {
    return exception_illegal_address;
  }
  for (int i = 0; i < count; ++i) {
    switch (address + i) {
      case mm::holding_watchdog_timeout_ms:
        words[i] = static_cast<std::uint16_t>(
            std::chrono::duration_cast<std::chrono::milliseconds>(watchdog_timeout_).count());
        break;
      case mm::holding_heater_pulse_limit:
        words[i] = static_cast<std::uint16_t>(
            std::chrono::duration_cast<std::chrono::milliseconds>(pulse_limit_).count() / 100);
        break;
      default:
        words[i] = 0;
    }
  }
  return 0;
}

int SimulatedFormer::write_coil(int address, bool on)
{
  std::lock_guard lock(mutex_);
  auto now = clock_.now();
  host_request_locked(now);
  if (injected_exception_ != 0) {
    return injected_exception_;
  }
  if (!in_range(address, 1, mm::coil_count)) {
    return exception_illegal_address;
  }
  if (on) {
    // Latched safe states refuse to switch an output on (docs/modbus.md).
    bool latched = estop_ || (status_ & mm::status_watchdog_tripped) != 0 ||
                   (address == mm::coil_heater && (status_ & mm::status_pulse_limit_reached) != 0);
    if (latched) {
      return exception_device_failure;
    }
  }
  if (address == mm::coil_heater) {
    set_heater_locked(on, now, "host");
  } else {
    set_pump_locked(on, now, "host");
  }
  return 0;
}

int SimulatedFormer::write_register(int address, std::uint16_t value)
{
  std::lock_guard lock(mutex_);
  auto now = clock_.now();
  host_request_locked(now);
  if (injected_exception_ != 0) {
    return injected_exception_;
  }
  switch (address) {
    case mm::holding_watchdog_timeout_ms:
      watchdog_timeout_ = std::chrono::milliseconds(value);
      emit_locked(now, "host", "watchdog_timeout_ms", value);
      return 0;
    case mm::holding_heater_pulse_limit:
      pulse_limit_ = std::chrono::milliseconds(100 * static_cast<int>(value));
      emit_locked(now, "host", "heater_pulse_limit_s", value / 10.0);
      // Arming a limit the running pulse already exceeds cuts at once (next advance).
      advance_locked(now);
      return 0;
    case mm::holding_clear_status:
      if (value != 1) {
        return exception_illegal_value;
      }
      status_ = 0;
      emit_locked(now, "host", "clear_status", 1);
      return 0;
    default:
      return exception_illegal_address;
  }
}

FormerState SimulatedFormer::state()
{
  std::lock_guard lock(mutex_);
  auto now = clock_.now();
  advance_locked(now);
  FormerState s;
  s.at = now;
  s.heater_commanded = heater_commanded_;
  s.pump_commanded = pump_commanded_;
  s.heater_relay = heater_commanded_ || heater_stuck_;
  s.pump_relay = pump_commanded_;
  s.clip_height_mm = clip_mm_;
  s.container_present = container_;
  s.estop_pressed = estop_;
  s.sheet_temp_c = sheet_temp_c_;
  s.vacuum_kpa = vacuum_kpa_;
  s.heater_pulse_seconds = heater_commanded_ ? base::to_seconds(now - pulse_start_) : 0.0;
  s.status_bits = status_;
  s.watchdog_timeout = watchdog_timeout_;
  s.pulse_limit = pulse_limit_;
  s.operator_busy = !plan_.empty();
  return s;
}

void SimulatedFormer::set_estop(bool pressed)
{
  std::lock_guard lock(mutex_);
  auto now = clock_.now();
  advance_locked(now);
  if (estop_ == pressed) {
    return;
  }
  estop_ = pressed;
  emit_locked(now, "input", "estop", pressed ? 1 : 0, "injected");
  if (pressed) {
    set_heater_locked(false, now, "estop");
    set_pump_locked(false, now, "estop");
  }
}

void SimulatedFormer::set_heater_stuck(bool stuck)
{
  std::lock_guard lock(mutex_);
  auto now = clock_.now();
  advance_locked(now);
  heater_stuck_ = stuck;
  emit_locked(now, "fault", "heater_stuck", stuck ? 1 : 0, "injected");
}

void SimulatedFormer::set_clip_frozen(bool frozen)
{
  std::lock_guard lock(mutex_);
  auto now = clock_.now();
  advance_locked(now);
  frozen_clip_mm_ = frozen ? std::optional<double>(clip_mm_) : std::nullopt;
  emit_locked(now, "fault", "clip_frozen", frozen ? 1 : 0, "injected");
}

void SimulatedFormer::jump_clip(double height_mm)
{
  std::lock_guard lock(mutex_);
  auto now = clock_.now();
  advance_locked(now);
  clip_mm_ = std::clamp(height_mm, 0.0, params_.clip_travel_mm);
  step_start_clip_mm_ = clip_mm_;
  if (frozen_clip_mm_) {
    frozen_clip_mm_ = clip_mm_;
  }
  emit_locked(now, "input", "clip_height_mm", clip_mm_, "jump (injected)");
}

void SimulatedFormer::inject_exception(int code)
{
  std::lock_guard lock(mutex_);
  injected_exception_ = std::clamp(code, 0, 11);
  emit_locked(clock_.now(), "fault", "exception", injected_exception_, "injected");
}

void SimulatedFormer::set_container_present(bool present)
{
  std::lock_guard lock(mutex_);
  auto now = clock_.now();
  advance_locked(now);
  if (container_ != present) {
    container_ = present;
    emit_locked(now, "input", "container_present", present ? 1 : 0, "set");
  }
}

}  // namespace thermoform::drivers
