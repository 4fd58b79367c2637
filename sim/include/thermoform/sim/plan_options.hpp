#pragma once
// Everything a user can ask of a plan, written once: `thermoform-sim plan` registers its command-line
// options from this table and the daemon reads a job's "plan" object through it, so a job file can say
// everything the command line can, with the same ranges and the same checks.

#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "thermoform/sim/simulation_settings.hpp"

namespace thermoform::sim {

/// The user's choices for one plan. Defaults are the command line's.
struct PlanOptions {
  std::string material = "pe-1mm";       ///< profile name in <config>/materials or a path
  std::string machine = "paper-former";  ///< profile name in <config>/machines or a path
  // How to read the model (Mold loading).
  // Unset units and up: the model format's own (mm and z; glTF m and y; docs/sim-inputs.md).
  std::optional<std::string> units;  ///< mm, cm, m or in
  std::optional<double> fit_mm;      ///< scale so the larger horizontal extent is this many mm
  std::optional<std::string> up;     ///< the model's up axis, "z" or "y"
  // The simulation.
  double max_triangle_area_mm2 = 2.0;
  double bending_stiffness_n_mm = 0.0;  ///< experimental hinge bending, 0: a pure membrane
  std::string membrane = "relaxed";     ///< "relaxed" (no compressive stress) or "paper" (Eq. 2)
  /// The share of Eq. 2 the relaxed membrane keeps where it is wrinkled or slack.
  double residual_stiffness = kDefaultResidualStiffness;
  double loading_step_mm = 2.0;
  int pressure_ramp_steps = 16;
  int max_hold_steps = 30;
  // The stages after forming: air pockets, vents, the vented model, the pattern and the pictures.
  double vent_threshold_mm3 = 1.0;
  bool vents = true;
  /// The user's vents (DIR/vents.json's layout, model coordinates) instead of the placed ones.
  std::string vents_file;
  std::string texture;  ///< PNG or JPEG, overrides the model's material
  std::string color;    ///< "#rrggbb" or "r,g,b", instead of a texture
  bool grid_texture = false;
  double dpi = 300.0;
  bool color_compensation = true;
  bool kit = true;  ///< the fabrication kit in DIR/kit/ and the pin holes in the vented model (docs/kit.md)
};

/// How a value is written: on the command line a flag takes no value and its presence sets the
/// option to `flag_sets`; in JSON it is a boolean.
enum class PlanOptionType { number, integer, text, flag };

/// One row of the table.
struct PlanOptionSpec {
  std::string_view cli;       ///< "--max-triangle-area"
  std::string_view json_key;  ///< "max_triangle_area_mm2"; empty: a job says it outside "plan"
  PlanOptionType type = PlanOptionType::number;
  std::string_view help;
  bool flag_sets = true;  ///< for flags: the value the flag's presence gives ("--no-vents": false)
  /// For numbers and integers: the allowed range (`min_exclusive`: the value must exceed `min`).
  double min = -1e300;
  double max = 1e300;
  bool min_exclusive = false;
  /// For text: the allowed values, empty for any.
  std::span<const std::string_view> choices;
  /// The field the row reads and writes (exactly one is set, by type).
  double PlanOptions::*number = nullptr;
  std::optional<double> PlanOptions::*optional_number = nullptr;
  int PlanOptions::*integer = nullptr;
  std::string PlanOptions::*text = nullptr;
  std::optional<std::string> PlanOptions::*optional_text = nullptr;  ///< text that may stay unset
  bool PlanOptions::*flag = nullptr;
};

/// Every option, in the order `thermoform-sim plan --help` lists them.
[[nodiscard]] std::span<const PlanOptionSpec> plan_option_table();

/// Which name an error uses for an option: the command line's ("--dpi") or the job file's
/// ("job.plan.dpi").
enum class PlanOptionNaming { command_line, job };

/// Checks every value's range (and the choices of units, up and color). Throws InputError with one
/// line naming the option as `naming` says: "--dpi: must be in [10, 2400], got 5".
void validate_plan_options(const PlanOptions& options, PlanOptionNaming naming);

/// The range check validate_plan_options makes of the number option `cli` ("--residual-stiffness"),
/// for other commands that take the same option: empty when `value` is finite and in range, else
/// the problem without the option's name ("must be in [0, 1], got nan").
[[nodiscard]] std::string plan_number_problem(std::string_view cli, double value);

/// Sets the options a job's "plan" object names: keys are the table's json_key, values of the row's
/// type. Unknown keys, wrong types and out-of-range values throw InputError naming
/// "<where>.<key>". Then validates everything as validate_plan_options(options, job).
void apply_plan_json(PlanOptions& options, const nlohmann::json& plan, std::string_view where = "job.plan");

}  // namespace thermoform::sim
