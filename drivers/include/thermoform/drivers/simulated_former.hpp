#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>

#include "thermoform/base/clock.hpp"
#include "thermoform/base/enum_names.hpp"

namespace thermoform::drivers {

/// Physical parameters of the simulated vacuum former.
struct FormerParams {
  double initial_clip_height_mm = 0.0;  ///< the clip starts at its lower stop (heating position)
  bool initial_container_present = false;
  bool has_sheet_temp_sensor = true;
  double ambient_c = 20.0;
  double heater_equilibrium_c = 180.0;  ///< sheet temperature the heater tends to
  double heating_time_constant_seconds = 120.0;
  double cooling_time_constant_seconds = 240.0;
  double vacuum_max_kpa = 80.0;  ///< reached when the pump runs with the sheet sealed
  double vacuum_time_constant_seconds = 1.0;
  double clip_travel_mm = 120.0;
};

/// What the simulated operator is asked to do (the daemon's prompts, Sec. 6.3).
enum class OperatorAction {
  prepare_heating,                       ///< remove the container if present and lower the clip to 0
  raise_clip_load_container_lower_clip,  ///< after heating: raise, load the model container, lower
  remove_part,                           ///< after forming: raise the clip and take the container out
};

/// The names of the actions, e.g. "raise_clip_load_container_lower_clip", also the control socket words
/// (base::name_of, base::from_name).
constexpr std::array<base::EnumName<OperatorAction>, 3> enum_names(OperatorAction)
{
  using enum OperatorAction;
  return {{{prepare_heating, "prepare_heating"},
           {raise_clip_load_container_lower_clip, "raise_clip_load_container_lower_clip"},
           {remove_part, "remove_part"}}};
}

/// How the operator reacts. In `automatic` mode he also watches the machine like a trained operator:
/// when a heater pulse of at least min_heat_seconds ends with the clip down and no container, he does
/// raise_clip_load_container_lower_clip; when the pump stops after running with the container in, he
/// does remove_part. In `prompted` mode he only acts on request(). Delays are multiplied by `slowness`.
struct OperatorBehaviour {
  enum class Mode { automatic, prompted };
  Mode mode = Mode::prompted;
  double reaction_seconds = 1.0;       ///< from prompt/observation to the first movement
  double clip_speed_mm_per_s = 100.0;  ///< crank speed
  double raised_mm = 80.0;             ///< how high he raises the clip to load or remove the container
  double load_seconds = 2.0;           ///< putting the container in (clip raised)
  double remove_seconds = 2.0;         ///< taking it out
  double slowness = 1.0;               ///< misbehaviour "too slow": every delay and movement times this
  double min_heat_seconds = 1.0;       ///< automatic mode: shorter pulses are not "heating done"
  bool never_comes = false;            ///< misbehaviour: ignores every prompt and observation
  /// Misbehaviour: this many seconds into a heater pulse he lifts the clip by disturb_lift_mm and puts
  /// it back down (disturb_hold_seconds later).
  std::optional<double> disturb_after_seconds;
  double disturb_lift_mm = 30.0;
  double disturb_hold_seconds = 2.0;
};

/// One recorded change the device saw (for mockdev --record and tests).
struct FormerEvent {
  base::TimePoint at;
  std::string kind;  ///< "output" (coil), "input" (a physical input changed), "fault", "operator", "host"
  std::string name;  ///< e.g. "heater", "clip_height_mm", "watchdog_tripped", "raise_clip_..."
  double value = 0;  ///< 0/1 for bits, mm / degC / kPa / s for analog values
  std::string detail;
};

/// Everything observable about the simulated machine at one instant.
struct FormerState {
  base::TimePoint at;
  bool heater_commanded = false, pump_commanded = false;
  bool heater_relay = false, pump_relay = false;  ///< physical relays (commanded, or stuck)
  double clip_height_mm = 0;
  bool container_present = false;
  bool estop_pressed = false;
  double sheet_temp_c = 0;
  double vacuum_kpa = 0;
  double heater_pulse_seconds = 0;
  std::uint16_t status_bits = 0;
  base::Duration watchdog_timeout{};
  base::Duration pulse_limit{};
  bool operator_busy = false;
};

class SimulatedFormer;

/// The person at the machine, simulated. Owned by a SimulatedFormer; see OperatorBehaviour.
class SimulatedOperator {
 public:
  /// Asks the operator to do `action`; he starts after reaction_seconds unless never_comes. Requests
  /// queue behind the one he is doing.
  void request(OperatorAction action);
  /// Replaces the behaviour (takes effect for the next action).
  void set_behaviour(const OperatorBehaviour& behaviour);
  /// The current behaviour.
  [[nodiscard]] OperatorBehaviour behaviour() const;
  /// True while he has queued or ongoing work.
  [[nodiscard]] bool busy() const;

 private:
  friend class SimulatedFormer;
  explicit SimulatedOperator(SimulatedFormer& former) : former_(former) {}
  SimulatedFormer& former_;
};

/// A simulated vacuum former behind the default Modbus register map (modbus_map.hpp), on an injected
/// clock: heater and pump relays, the hand-cranked sheet clip, the container switch, the e-stop, a
/// sheet temperature and vacuum model, the device-side communication watchdog and heater pulse
/// limit, the simulated operator, and fault injection. Both the in-process mock backend and
/// thermoform-mockdev serve this class, so they cannot drift apart.
///
/// Time advances lazily: every call first processes all events up to clock.now() in time order, so
/// events carry exact timestamps even if nobody asked for a while. Register calls count as host
/// requests and refresh the watchdog. Thread-safe (one internal mutex).
class SimulatedFormer {
 public:
  /// `clock` must outlive the former.
  SimulatedFormer(const base::Clock& clock, FormerParams params = {}, OperatorBehaviour behaviour = {});
  SimulatedFormer(const SimulatedFormer&) = delete;
  SimulatedFormer& operator=(const SimulatedFormer&) = delete;

  // Register access, as a Modbus server sees it. Each returns 0 or a Modbus exception code
  // (2 ILLEGAL DATA ADDRESS out of the map, 3 ILLEGAL DATA VALUE, 4 SERVER DEVICE FAILURE when an output
  // is latched off), or the injected exception code if one is set.
  int read_coils(int address, int count, std::uint8_t* bits);
  int read_discrete_inputs(int address, int count, std::uint8_t* bits);
  int read_input_registers(int address, int count, std::uint16_t* words);
  int read_holding_registers(int address, int count, std::uint16_t* words);
  int write_coil(int address, bool on);
  int write_register(int address, std::uint16_t value);

  /// Processes all events up to clock.now() (mockdev calls this every few ms so cut-offs happen on
  /// time in real time too).
  void tick();
  /// The machine's state now.
  [[nodiscard]] FormerState state();
  /// The operator.
  SimulatedOperator& machine_operator() { return operator_; }

  // Fault injection.
  /// Presses or releases the e-stop (pressing forces both outputs off).
  void set_estop(bool pressed);
  /// Welds the heater relay on (it stays on whatever the coil says) or repairs it.
  void set_heater_stuck(bool stuck);
  /// Freezes the clip height sensor at its current reading, or unfreezes it.
  void set_clip_frozen(bool frozen);
  /// Makes the clip sensor report `height_mm` at once (a jump), moving the clip there.
  void jump_clip(double height_mm);
  /// Makes every register call answer with Modbus exception `code` (1..11), or 0 to stop.
  void inject_exception(int code);
  /// Places the container in or out directly (test setup, bypassing the operator).
  void set_container_present(bool present);

  /// Called (under the former's lock: do not call back into it) for every event.
  void set_event_sink(std::function<void(const FormerEvent&)> sink);

 private:
  friend class SimulatedOperator;
  struct Step {
    enum class Kind { wait, move_clip, set_container, done } kind;
    double seconds = 0;
    double target_mm = 0;
    bool present = false;
    std::string label;
  };

  void advance_locked(base::TimePoint now);
  void advance_continuous_locked(base::TimePoint from, base::TimePoint to);
  void host_request_locked(base::TimePoint now);
  void set_heater_locked(bool on, base::TimePoint at, const std::string& why);
  void set_pump_locked(bool on, base::TimePoint at, const std::string& why);
  void plan_locked(OperatorAction action, base::TimePoint now, bool observed);
  void emit_locked(base::TimePoint at, const char* kind, const std::string& name, double value,
                   const std::string& detail = {});
  [[nodiscard]] double step_duration_locked(const Step& step) const;
  [[nodiscard]] double reported_clip_mm_locked() const;

  const base::Clock& clock_;
  FormerParams params_;
  OperatorBehaviour behaviour_;
  SimulatedOperator operator_;
  mutable std::mutex mutex_;
  std::function<void(const FormerEvent&)> sink_;

  base::TimePoint last_;  ///< events processed up to here
  bool heater_commanded_ = false, pump_commanded_ = false;
  bool heater_stuck_ = false;
  bool estop_ = false;
  double clip_mm_ = 0;
  std::optional<double> frozen_clip_mm_;
  bool container_ = false;
  double sheet_temp_c_ = 20;
  double vacuum_kpa_ = 0;
  base::TimePoint pulse_start_{};
  std::uint16_t status_ = 0;
  base::Duration watchdog_timeout_{};
  base::Duration pulse_limit_{};
  base::TimePoint last_request_{};
  int injected_exception_ = 0;
  bool pump_ran_with_container_ = false;

  std::deque<Step> plan_;
  base::TimePoint step_started_{};
  double step_start_clip_mm_ = 0;
};

}  // namespace thermoform::drivers

namespace thermoform::drivers {

/// Applies one line of the fault-injection/operator command language (docs/drivers.md) that concerns
/// the simulated machine: "estop on|off", "stick-heater on|off", "freeze-clip on|off", "jump-clip MM",
/// "exception CODE" (0 ends it), "container in|out", "operator ACTION", "state". Returns the reply
/// line ("ok", a JSON state, or "error: ..."), or nullopt if the command is not one of these (mockdev
/// handles the connection-level ones itself).
[[nodiscard]] std::optional<std::string> apply_former_command(SimulatedFormer& former,
                                                              const std::string& line);

/// The state as one JSON object line (for "state" and the recorder).
[[nodiscard]] std::string former_state_json(const FormerState& state);

}  // namespace thermoform::drivers
