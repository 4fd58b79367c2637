#include "thermoform/daemon_core/forming.hpp"

#include <fmt/format.h>

#include <cmath>
#include <exception>

namespace thermoform::daemon_core {

std::optional<std::string> SafetySupervisor::check(bool heater_on, base::TimePoint now)
{
  if (!heater_on) {
    heater_on_since_.reset();
    return std::nullopt;
  }
  if (!heater_on_since_) {
    heater_on_since_ = now;
  }
  const double on_seconds = base::to_seconds(now - *heater_on_since_);
  if (on_seconds > cap_seconds()) {
    return fmt::format("safety supervisor: heater on for {:.3f} s, cap {:.3f} s", on_seconds, cap_seconds());
  }
  return std::nullopt;
}

FormingController::FormingController(MachinePort& port, const base::Clock& clock, ClipLimits clip,
                                     FormingEvents events, double prompt_timeout_seconds)
    : port_(port),
      clock_(clock),
      clip_(clip),
      events_(std::move(events)),
      prompt_timeout_seconds_(prompt_timeout_seconds)
{
}

void FormingController::drive_safe() noexcept
{
  // The audit log records when the outputs were commanded off: on a bus that no longer answers,
  // all_off() returns only after its timeouts (the device's watchdog and pulse limit act meanwhile).
  const auto now = clock_.now();
  port_.all_off();
  heater_cmd_ = false;
  pump_cmd_ = false;
  supervisor_.forbid_heating();
  if (events_.output_changed) {
    events_.output_changed("heater", false, now);
    events_.output_changed("pump", false, now);
  }
}

void FormingController::set_heater(bool on)
{
  const auto commanded_at = clock_.now();
  try {
    port_.set_heater(on);
  } catch (const std::exception& e) {
    fault(fmt::format("device error switching the heater {}: {}", on ? "on" : "off", e.what()),
          on ? std::nullopt : std::optional(commanded_at));
    return;
  }
  if (heater_cmd_ != on) {
    heater_cmd_ = on;
    if (events_.output_changed) {
      events_.output_changed("heater", on, clock_.now());
    }
  }
}

void FormingController::set_pump(bool on)
{
  const auto commanded_at = clock_.now();
  try {
    port_.set_pump(on);
  } catch (const std::exception& e) {
    fault(fmt::format("device error switching the pump {}: {}", on ? "on" : "off", e.what()),
          on ? std::nullopt : std::optional(commanded_at));
    return;
  }
  if (pump_cmd_ != on) {
    pump_cmd_ = on;
    if (events_.output_changed) {
      events_.output_changed("pump", on, clock_.now());
    }
  }
}

void FormingController::enter(FormingStep step)
{
  step_ = step;
  step_started_ = clock_.now();
  step_deadline_.reset();
  if (events_.step_changed) {
    events_.step_changed(job_id_, step);
  }
}

void FormingController::finish(FormingEnd end, const std::string& reason)
{
  const std::string job = job_id_;
  step_ = FormingStep::idle;
  step_deadline_.reset();
  job_id_.clear();
  supervisor_.forbid_heating();
  if (events_.step_changed) {
    events_.step_changed(job, FormingStep::idle);
  }
  if (events_.finished) {
    events_.finished(job, end, reason);
  }
}

void FormingController::fault(const std::string& reason, std::optional<base::TimePoint> off_commanded_at)
{
  const bool heater_was = heater_cmd_;
  const bool pump_was = pump_cmd_;
  const auto now = off_commanded_at.value_or(clock_.now());  // before all_off's timeouts, as in drive_safe
  port_.all_off();
  heater_cmd_ = false;
  pump_cmd_ = false;
  supervisor_.forbid_heating();
  if (events_.output_changed) {
    if (heater_was) {
      events_.output_changed("heater", false, now);
    }
    if (pump_was) {
      events_.output_changed("pump", false, now);
    }
  }
  if (!faulted_) {
    faulted_ = true;
    fault_reason_ = reason;
    if (events_.latch_changed) {
      events_.latch_changed(true, reason);
    }
  }
  if (step_ != FormingStep::idle) {
    finish(FormingEnd::failed, reason);
  }
}

std::optional<std::string> FormingController::reset()
{
  if (!faulted_) {
    return std::nullopt;
  }
  auto in = port_.scan();
  if (in.interrupted) {
    return std::string("interrupted by an e-stop: try again");
  }
  inputs_ = in;
  scanned_ = true;
  if (!inputs_.connected) {
    return fmt::format("device not connected ({})", inputs_.error);
  }
  if (inputs_.estop_pressed) {
    return std::string("e-stop is still pressed: release it first");
  }
  if (inputs_.heater_on || inputs_.pump_on) {
    port_.all_off();
    return std::string("heater or pump readback is still on");
  }
  try {
    port_.clear_device_faults();
  } catch (const std::exception& e) {
    return fmt::format("clearing the device's latched cut-offs failed: {}", e.what());
  }
  faulted_ = false;
  fault_reason_.clear();
  if (events_.latch_changed) {
    events_.latch_changed(false, "");
  }
  return std::nullopt;
}

std::optional<std::string> FormingController::preflight_problem() const
{
  if (!scanned_) {
    return std::string("the machine has not been scanned yet");
  }
  if (!inputs_.connected) {
    return fmt::format("device not connected ({})", inputs_.error);
  }
  if (inputs_.estop_pressed) {
    return std::string("e-stop is pressed");
  }
  if (!inputs_.device_fault.empty()) {
    return inputs_.device_fault + ": machine.reset clears it";
  }
  if (inputs_.heater_on) {
    return std::string("the heater is on");
  }
  if (inputs_.pump_on) {
    return std::string("the pump is on");
  }
  if (inputs_.container_present) {
    return std::string("a container is on the bed: remove it before heating");
  }
  if (!clip_down()) {
    return fmt::format("the clip is not down in the heating position ({:.1f} mm > {:.1f} mm)",
                       inputs_.clip_height_mm, clip_.down_max_mm);
  }
  return std::nullopt;
}

std::optional<std::string> FormingController::start(const std::string& job_id, const HeatRecipe& recipe)
{
  if (faulted_) {
    return fmt::format("machine is faulted ({}): reset it first", fault_reason_);
  }
  if (step_ != FormingStep::idle) {
    return fmt::format("machine is busy forming job {}", job_id_);
  }
  if (!(recipe.heat_seconds > 0.0) || !(recipe.transfer_limit_seconds > 0.0) ||
      !(recipe.vacuum_hold_seconds >= 0.0)) {
    return std::string("the heat recipe has non-positive times");
  }
  if (auto problem = preflight_problem()) {
    return "preflight: " + *problem;
  }
  job_id_ = job_id;
  recipe_ = recipe;
  enter(FormingStep::await_sheet);
  step_deadline_ = step_started_ + base::from_seconds(prompt_timeout_seconds_);
  if (events_.prompt) {
    events_.prompt(job_id_, "sheet_loaded", "clamp the printed sheet in the clip, then confirm sheet_loaded",
                   step_deadline_);
  }
  return std::nullopt;
}

std::optional<std::string> FormingController::confirm(const std::string& job_id, const std::string& step)
{
  if (step_ == FormingStep::idle || job_id != job_id_) {
    return fmt::format("job {} is not forming", job_id);
  }
  if (step_ == FormingStep::await_sheet && step == "sheet_loaded") {
    if (auto problem = preflight_problem()) {
      return "preflight: " + *problem;
    }
    try {
      port_.arm_heater_pulse_limit(std::chrono::milliseconds(
          static_cast<long long>(std::llround(recipe_.heat_seconds * 1000.0)) + 500));
    } catch (const std::exception& e) {
      fault(fmt::format("device error arming the heater pulse limit: {}", e.what()));
      return fault_reason_;
    }
    heat_clip_height_mm_ = inputs_.clip_height_mm;
    supervisor_.allow_heating(recipe_.heat_seconds);
    set_heater(true);
    if (faulted_) {
      return fault_reason_;
    }
    enter(FormingStep::heating);
    step_deadline_ = step_started_ + base::from_seconds(recipe_.heat_seconds);
    return std::nullopt;
  }
  if (step_ == FormingStep::await_removal && step == "removed") {
    finish(FormingEnd::done, "");
    return std::nullopt;
  }
  return fmt::format("job {} is in step {}, not waiting for {}", job_id, base::name_of(step_), step);
}

std::optional<std::string> FormingController::cancel(const std::string& job_id)
{
  if (step_ == FormingStep::idle || job_id != job_id_) {
    return fmt::format("job {} is not forming", job_id);
  }
  const bool heater_was = heater_cmd_;
  const bool pump_was = pump_cmd_;
  port_.all_off();
  heater_cmd_ = false;
  pump_cmd_ = false;
  if (events_.output_changed) {
    const auto now = clock_.now();
    if (heater_was) {
      events_.output_changed("heater", false, now);
    }
    if (pump_was) {
      events_.output_changed("pump", false, now);
    }
  }
  finish(FormingEnd::cancelled, fmt::format("cancelled by the operator during {}", base::name_of(step_)));
  return std::nullopt;
}

std::optional<double> FormingController::remaining_seconds() const
{
  if (!step_deadline_ || step_ == FormingStep::await_sheet) {
    return std::nullopt;
  }
  return std::max(0.0, base::to_seconds(*step_deadline_ - clock_.now()));
}

std::optional<base::TimePoint> FormingController::next_deadline() const
{
  return step_deadline_;
}

void FormingController::tick()
{
  auto in = port_.scan();
  if (in.interrupted) {
    return;  // given up for the e-stop waiting behind it: the last full scan stands until the next
  }
  inputs_ = in;
  scanned_ = true;
  const auto now = clock_.now();
  if (auto why = supervisor_.check(inputs_.heater_on || heater_cmd_, now)) {
    fault(*why);
    return;
  }
  if (!inputs_.connected) {
    if (!faulted_ || step_ != FormingStep::idle) {
      fault(fmt::format("device lost: {}", inputs_.error.empty() ? "no answer" : inputs_.error));
    }
    return;
  }
  if (inputs_.estop_pressed) {
    if (!faulted_ || step_ != FormingStep::idle) {
      fault("e-stop pressed");
    }
    return;
  }
  if (!inputs_.device_fault.empty() && (!faulted_ || step_ != FormingStep::idle)) {
    fault(inputs_.device_fault);
    return;
  }
  if (step_ == FormingStep::idle && !faulted_ && (inputs_.heater_on || inputs_.pump_on) && !heater_cmd_ &&
      !pump_cmd_) {
    // Something switched an output behind our back: that is a fault, not a state to tolerate.
    fault(fmt::format("{} readback on while idle", inputs_.heater_on ? "heater" : "pump"));
    return;
  }
  advance();
}

void FormingController::act_on_deadline()
{
  if ((step_ == FormingStep::heating || step_ == FormingStep::vacuum) && step_deadline_ &&
      clock_.now() >= *step_deadline_) {
    advance();
  }
}

void FormingController::advance()
{
  const auto now = clock_.now();
  switch (step_) {
    case FormingStep::idle:
      return;
    case FormingStep::await_sheet:
      if (step_deadline_ && now >= *step_deadline_) {
        fault(fmt::format("timeout: sheet_loaded not confirmed within {:.0f} s", prompt_timeout_seconds_));
      }
      return;
    case FormingStep::heating: {
      if (std::abs(inputs_.clip_height_mm - heat_clip_height_mm_) > clip_.moved_tolerance_mm) {
        fault(fmt::format("clip moved while heating ({:.1f} mm -> {:.1f} mm)", heat_clip_height_mm_,
                          inputs_.clip_height_mm));
        return;
      }
      if (now >= *step_deadline_) {
        set_heater(false);
        supervisor_.forbid_heating();
        if (step_ == FormingStep::idle) {
          return;  // switching off failed and faulted
        }
        enter(FormingStep::transfer);
        transfer_raised_ = false;
        step_deadline_ = step_started_ + base::from_seconds(recipe_.transfer_limit_seconds);
        if (events_.prompt) {
          events_.prompt(job_id_, "transfer", "raise the clip, load the model container and lower the clip",
                         step_deadline_);
        }
        return;
      }
      if (!inputs_.heater_on && base::to_seconds(now - step_started_) > 0.5) {
        fault("heater readback off while heating: the device cut it");
      }
      return;
    }
    case FormingStep::transfer:
      if (now > *step_deadline_) {
        fault(fmt::format("transfer took longer than {:.0f} s: the sheet has cooled, the recipe is broken",
                          recipe_.transfer_limit_seconds));
        return;
      }
      transfer_raised_ = transfer_raised_ || clip_raised();
      if (transfer_raised_ && clip_down() && inputs_.container_present) {
        set_pump(true);
        if (step_ == FormingStep::idle) {
          return;
        }
        enter(FormingStep::vacuum);
        step_deadline_ = step_started_ + base::from_seconds(recipe_.vacuum_hold_seconds);
      }
      return;
    case FormingStep::vacuum:
      if (now >= *step_deadline_) {
        set_pump(false);
        if (step_ == FormingStep::idle) {
          return;
        }
        enter(FormingStep::await_removal);
        if (events_.prompt) {
          events_.prompt(job_id_, "removed",
                         "raise the clip, remove and trim the formed part, then confirm removed",
                         std::nullopt);
        }
      }
      return;
    case FormingStep::await_removal:
      return;
  }
}

}  // namespace thermoform::daemon_core
