#pragma once
// The forming sequence of Sec. 6.3 with the heat recipe enforced, the fault latch, and the
// independent safety supervisor.

#include <array>
#include <functional>
#include <optional>
#include <string>

#include "thermoform/base/clock.hpp"
#include "thermoform/base/enum_names.hpp"
#include "thermoform/daemon_core/machine_port.hpp"

namespace thermoform::daemon_core {

/// The parts of a material profile the machine enforces.
struct HeatRecipe {
  double heat_seconds = 300.0;
  double transfer_limit_seconds = 20.0;
  double vacuum_hold_seconds = 30.0;
};

/// Clip positions in mm of clip height (from the machine configuration).
struct ClipLimits {
  double down_max_mm = 2.0;         ///< at or below: the clip is down (on the bed or the container)
  double raised_min_mm = 40.0;      ///< at or above: the clip is raised for loading the container
  double moved_tolerance_mm = 1.0;  ///< heating: more movement than this is "clip moved"
};

/// Steps of one forming run.
enum class FormingStep { idle, await_sheet, heating, transfer, vacuum, await_removal };
/// The step names of machine.state's "step" and job.progress's "phase" (base::name_of).
constexpr std::array<base::EnumName<FormingStep>, 6> enum_names(FormingStep)
{
  using enum FormingStep;
  return {{{idle, "idle"},
           {await_sheet, "await_sheet"},
           {heating, "heating"},
           {transfer, "transfer"},
           {vacuum, "vacuum"},
           {await_removal, "await_removal"}}};
}

/// How a forming run ended.
enum class FormingEnd { done, failed, cancelled };

/// What the controller tells the rest of the daemon. Every callback runs on the caller's thread,
/// inside tick()/confirm()/...; none may call back into the controller.
struct FormingEvents {
  std::function<void(const std::string& output, bool on, base::TimePoint at)> output_changed;
  std::function<void(const std::string& job_id, FormingStep step)> step_changed;
  /// A prompt the operator answers with operator.confirm(job, step); deadline nullopt = none.
  std::function<void(const std::string& job_id, const std::string& step, const std::string& text,
                     std::optional<base::TimePoint> deadline)>
      prompt;
  std::function<void(const std::string& job_id, FormingEnd end, const std::string& reason)> finished;
  std::function<void(bool faulted, const std::string& reason)> latch_changed;
};

/// Caps the heater at the armed limit + 1 s, reading the heater readback and the commanded state
/// and nothing of the sequencer. When idle the limit is the 1 s grace alone.
class SafetySupervisor {
 public:
  /// The heater may be on for at most heat_seconds + 1 s from now on.
  void allow_heating(double heat_seconds) noexcept { allowed_seconds_ = heat_seconds; }
  /// Back to "heater must be off".
  void forbid_heating() noexcept { allowed_seconds_ = 0.0; }
  /// Called every scan (before the sequencer). Returns a reason when the heater must be cut now.
  [[nodiscard]] std::optional<std::string> check(bool heater_on, base::TimePoint now);
  /// The cap in seconds including the 1 s grace.
  [[nodiscard]] double cap_seconds() const noexcept { return allowed_seconds_ + grace_seconds; }

  static constexpr double grace_seconds = 1.0;

 private:
  double allowed_seconds_ = 0.0;
  std::optional<base::TimePoint> heater_on_since_;
};

/// Drives one machine: the fault latch, the sequencer of the forming steps, the supervisor.
/// Single-threaded: call everything from one thread (thermoformd's machine thread, MachineLoop).
class FormingController {
 public:
  FormingController(MachinePort& port, const base::Clock& clock, ClipLimits clip, FormingEvents events,
                    double prompt_timeout_seconds = 600.0);

  /// Drives outputs safe (start-up, shutdown). Never throws.
  void drive_safe() noexcept;

  /// One scan: read inputs, run the supervisor, advance the sequence. A scan the port gave up
  /// (MachineInputs::interrupted, for an e-stop) changes nothing. Never throws.
  void tick();

  /// At the end of heating or of the vacuum hold: switches the output off now, on the last scan's
  /// inputs, instead of after a fresh scan (on a slow bus a scan would add its wire time to the heat).
  /// Does nothing in any other step or before the deadline. Never throws.
  void act_on_deadline();

  /// Starts forming job_id: checks the preflight on the last scan, then prompts sheet_loaded.
  /// Returns an error text (and starts nothing) when the machine is faulted, busy or not ready.
  [[nodiscard]] std::optional<std::string> start(const std::string& job_id, const HeatRecipe& recipe);

  /// The operator confirms a prompt. Returns an error text if the step is not the one awaited.
  [[nodiscard]] std::optional<std::string> confirm(const std::string& job_id, const std::string& step);

  /// Cancels the running job (outputs safe, job cancelled, no latch). Error text if it is not running.
  [[nodiscard]] std::optional<std::string> cancel(const std::string& job_id);

  /// Any fault: outputs safe, latch set with reason, the running job failed. `off_commanded_at`: when the
  /// off was first commanded, if earlier (a write that failed); the audit log records that instant.
  void fault(const std::string& reason, std::optional<base::TimePoint> off_commanded_at = std::nullopt);

  /// Clears the latch if the inputs are safe now; else returns why not.
  [[nodiscard]] std::optional<std::string> reset();

  [[nodiscard]] bool faulted() const noexcept { return faulted_; }
  [[nodiscard]] const std::string& fault_reason() const noexcept { return fault_reason_; }
  [[nodiscard]] FormingStep step() const noexcept { return step_; }
  [[nodiscard]] const std::string& job_id() const noexcept { return job_id_; }
  [[nodiscard]] const MachineInputs& last_inputs() const noexcept { return inputs_; }
  [[nodiscard]] bool heater_commanded() const noexcept { return heater_cmd_; }
  [[nodiscard]] bool pump_commanded() const noexcept { return pump_cmd_; }
  /// Seconds left in the current timed step (heating, transfer, vacuum); nullopt otherwise.
  [[nodiscard]] std::optional<double> remaining_seconds() const;
  /// The next instant tick() must run at for exact timing (end of heat/transfer/hold).
  [[nodiscard]] std::optional<base::TimePoint> next_deadline() const;
  [[nodiscard]] const SafetySupervisor& supervisor() const noexcept { return supervisor_; }

 private:
  void set_heater(bool on);
  void set_pump(bool on);
  void enter(FormingStep step);
  void finish(FormingEnd end, const std::string& reason);
  [[nodiscard]] std::optional<std::string> preflight_problem() const;
  bool clip_down() const { return inputs_.clip_height_mm <= clip_.down_max_mm; }
  bool clip_raised() const { return inputs_.clip_height_mm >= clip_.raised_min_mm; }
  void advance();

  MachinePort& port_;
  const base::Clock& clock_;
  ClipLimits clip_;
  FormingEvents events_;
  double prompt_timeout_seconds_;
  SafetySupervisor supervisor_;
  MachineInputs inputs_;
  bool scanned_ = false;
  bool faulted_ = false;
  std::string fault_reason_;
  bool heater_cmd_ = false;
  bool pump_cmd_ = false;
  FormingStep step_ = FormingStep::idle;
  std::string job_id_;
  HeatRecipe recipe_;
  base::TimePoint step_started_{};
  std::optional<base::TimePoint> step_deadline_;
  double heat_clip_height_mm_ = 0.0;
  bool transfer_raised_ = false;
};

}  // namespace thermoform::daemon_core
