#include "thermoform/sim/plan_options.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "thermoform/base/strict_json.hpp"
#include "thermoform/sim/errors.hpp"

#include "pattern/texture.hpp"

namespace thermoform::sim {

namespace {

constexpr double kUnbounded = 1e300;
constexpr std::array<std::string_view, 4> kUnits{"mm", "cm", "m", "in"};
constexpr std::array<std::string_view, 2> kUpAxes{"z", "y"};
constexpr std::array<std::string_view, 2> kMembraneModels{"relaxed", "paper"};

PlanOptionSpec make_row(std::string_view cli, std::string_view key, PlanOptionType type,
                        std::string_view help)
{
  PlanOptionSpec row;
  row.cli = cli;
  row.json_key = key;
  row.type = type;
  row.help = help;
  return row;
}

PlanOptionSpec number_row(std::string_view cli, std::string_view key, std::string_view help,
                          double PlanOptions::*field, double min, double max, bool min_exclusive = false)
{
  PlanOptionSpec row = make_row(cli, key, PlanOptionType::number, help);
  row.number = field;
  row.min = min;
  row.max = max;
  row.min_exclusive = min_exclusive;
  return row;
}

PlanOptionSpec integer_row(std::string_view cli, std::string_view key, std::string_view help,
                           int PlanOptions::*field, double min, double max)
{
  PlanOptionSpec row = make_row(cli, key, PlanOptionType::integer, help);
  row.integer = field;
  row.min = min;
  row.max = max;
  return row;
}

PlanOptionSpec text_row(std::string_view cli, std::string_view key, std::string_view help,
                        std::string PlanOptions::*field, std::span<const std::string_view> choices = {})
{
  PlanOptionSpec row = make_row(cli, key, PlanOptionType::text, help);
  row.text = field;
  row.choices = choices;
  return row;
}

PlanOptionSpec optional_text_row(std::string_view cli, std::string_view key, std::string_view help,
                                 std::optional<std::string> PlanOptions::*field,
                                 std::span<const std::string_view> choices)
{
  PlanOptionSpec row = make_row(cli, key, PlanOptionType::text, help);
  row.optional_text = field;
  row.choices = choices;
  return row;
}

PlanOptionSpec flag_row(std::string_view cli, std::string_view key, std::string_view help,
                        bool PlanOptions::*field, bool flag_sets)
{
  PlanOptionSpec row = make_row(cli, key, PlanOptionType::flag, help);
  row.flag = field;
  row.flag_sets = flag_sets;
  return row;
}

const std::vector<PlanOptionSpec>& table()
{
  static const std::vector<PlanOptionSpec> rows = [] {
    std::vector<PlanOptionSpec> r;
    // material, machine, texture and the vent file are fields of the job itself, so they have no plan key.
    r.push_back(text_row("--material", "", "material profile name or path", &PlanOptions::material));
    r.push_back(text_row("--machine", "", "machine profile name or path", &PlanOptions::machine));
    r.push_back(optional_text_row(
        "--units", "units",
        "unit of the model's coordinates: mm, cm, m, in (default: the format's: mm; glTF m; 3MF "
        "its unit attribute)",
        &PlanOptions::units, kUnits));
    PlanOptionSpec fit = make_row("--fit-mm", "fit_mm", PlanOptionType::number,
                                  "scale so the larger horizontal extent is this many mm");
    fit.optional_number = &PlanOptions::fit_mm;
    fit.min = 0.0;
    fit.min_exclusive = true;
    r.push_back(fit);
    r.push_back(optional_text_row("--up", "up",
                                  "the model's up axis: z or y (default: the format's, z; glTF y)",
                                  &PlanOptions::up, kUpAxes));
    r.push_back(number_row("--max-triangle-area", "max_triangle_area_mm2", "sheet mesh bound in mm^2",
                           &PlanOptions::max_triangle_area_mm2, 0.0, kUnbounded, true));
    r.push_back(number_row(
        "--bending-stiffness", "bending_stiffness_n_mm",
        "experimental: hinge bending stiffness in N mm (0: the paper's pure membrane; docs/sim.md)",
        &PlanOptions::bending_stiffness_n_mm, 0.0, kUnbounded));
    r.push_back(text_row("--membrane", "membrane",
                         "membrane model: relaxed (no compressive stress, compressed directions wrinkle "
                         "below the mesh scale) or paper (Eq. 2 in compression too); docs/sim.md",
                         &PlanOptions::membrane, kMembraneModels));
    r.push_back(number_row("--residual-stiffness", "residual_stiffness",
                           "share of Eq. 2 the relaxed membrane keeps where it is wrinkled or slack (0: the "
                           "pure tension field; docs/sim.md)",
                           &PlanOptions::residual_stiffness, 0.0, 1.0));
    r.push_back(number_row("--loading-step", "loading_step_mm", "clip descent per loading step (mm)",
                           &PlanOptions::loading_step_mm, 0.0, kUnbounded, true));
    r.push_back(integer_row("--pressure-ramp-steps", "pressure_ramp_steps",
                            "vacuum steps from the first pressure to the machine's maximum",
                            &PlanOptions::pressure_ramp_steps, 1, 1000));
    r.push_back(integer_row("--max-hold-steps", "max_hold_steps",
                            "steps at full vacuum while vertices still attach", &PlanOptions::max_hold_steps,
                            0, 1000));
    r.push_back(number_row("--vent-threshold-mm3", "vent_threshold_mm3",
                           "air pockets below this volume merge into their parents or are dropped",
                           &PlanOptions::vent_threshold_mm3, 0.0, kUnbounded));
    r.push_back(flag_row("--no-vents", "vents", "do not cut vents (no DIR/vented_model.stl)",
                         &PlanOptions::vents, false));
    r.push_back(
        text_row("--vents-file", "",
                 "your vents instead of the placed ones: an edited DIR/vents.json (positions in model "
                 "coordinates; docs/formability.md)",
                 &PlanOptions::vents_file));
    r.push_back(text_row("--texture", "", "PNG or JPEG texture, overrides the model's material",
                         &PlanOptions::texture));
    r.push_back(text_row("--color", "color", "solid color #rrggbb or r,g,b (0..255) instead of a texture",
                         &PlanOptions::color));
    r.push_back(flag_row("--grid-texture", "grid_texture", "a calibration grid instead of a texture",
                         &PlanOptions::grid_texture, true));
    r.push_back(number_row("--dpi", "dpi", "pattern resolution", &PlanOptions::dpi, 10.0, 2400.0));
    r.push_back(
        flag_row("--no-kit", "kit",
                 "no fabrication kit (DIR/kit/: plate, spacer, kit.3mf, assembly.png) and no pin holes "
                 "in the vented model (docs/kit.md)",
                 &PlanOptions::kit, false));
    r.push_back(flag_row("--no-color-compensation", "color_compensation",
                         "do not scale pigment density by the sheet's stretch",
                         &PlanOptions::color_compensation, false));
    return r;
  }();
  return rows;
}

std::string option_name(const PlanOptionSpec& row, PlanOptionNaming naming, std::string_view where)
{
  if (naming == PlanOptionNaming::command_line || row.json_key.empty()) {
    return std::string(row.cli);
  }
  return fmt::format("{}.{}", where, row.json_key);
}

// Empty when `value` is finite and in the row's range, else the problem.
std::string range_problem(const PlanOptionSpec& row, double value)
{
  const bool low_ok = row.min_exclusive ? value > row.min : value >= row.min;
  if (std::isfinite(value) && low_ok && value <= row.max) {
    return {};
  }
  if (row.max < kUnbounded) {
    return fmt::format("must be in {}{:g}, {:g}], got {:g}", row.min_exclusive ? "(" : "[", row.min, row.max,
                       value);
  }
  return fmt::format("must be {} {:g}, got {:g}", row.min_exclusive ? ">" : ">=", row.min, value);
}

void check_range(const PlanOptionSpec& row, double value, const std::string& name)
{
  const std::string problem = range_problem(row, value);
  if (!problem.empty()) {
    throw InputError(fmt::format("{}: {}", name, problem));
  }
}

void validate(const PlanOptions& options, PlanOptionNaming naming, std::string_view where)
{
  for (const PlanOptionSpec& row : table()) {
    const std::string name = option_name(row, naming, where);
    if (row.number != nullptr) {
      check_range(row, options.*row.number, name);
    } else if (row.optional_number != nullptr) {
      if (const auto& value = options.*row.optional_number) {
        check_range(row, *value, name);
      }
    } else if (row.integer != nullptr) {
      check_range(row, options.*row.integer, name);
    } else if (!row.choices.empty() && (row.text != nullptr || (options.*row.optional_text).has_value())) {
      const std::string& value = row.text != nullptr ? options.*row.text : *(options.*row.optional_text);
      if (std::find(row.choices.begin(), row.choices.end(), value) == row.choices.end()) {
        throw InputError(
            fmt::format("{}: must be one of {}, got '{}'", name, fmt::join(row.choices, ", "), value));
      }
    }
  }
  if (!options.color.empty()) {
    (void)parse_color(options.color,
                      naming == PlanOptionNaming::command_line ? "--color" : fmt::format("{}.color", where));
  }
}

}  // namespace

std::span<const PlanOptionSpec> plan_option_table()
{
  return table();
}

std::string plan_number_problem(std::string_view cli, double value)
{
  for (const PlanOptionSpec& row : table()) {
    if (row.cli == cli && row.type == PlanOptionType::number) {
      return range_problem(row, value);
    }
  }
  throw std::logic_error(fmt::format("{} is not a number of the plan-option table", cli));
}

void validate_plan_options(const PlanOptions& options, PlanOptionNaming naming)
{
  validate(options, naming, "job.plan");
}

void apply_plan_json(PlanOptions& options, const nlohmann::json& plan, std::string_view where)
{
  try {
    base::ObjectReader r(plan, "", std::string(where));
    for (const PlanOptionSpec& row : table()) {
      if (row.json_key.empty()) {
        continue;
      }
      switch (row.type) {
        case PlanOptionType::number:
          if (const auto value = r.optional_number(row.json_key)) {
            if (row.optional_number != nullptr) {
              options.*row.optional_number = *value;
            } else {
              options.*row.number = *value;
            }
          }
          break;
        case PlanOptionType::integer:
          if (const auto value = r.optional_integer(row.json_key)) {
            // Checked before the narrowing to int; validate() below sees the int.
            check_range(row, static_cast<double>(*value), r.field(row.json_key));
            options.*row.integer = static_cast<int>(*value);
          }
          break;
        case PlanOptionType::text:
          if (auto value = r.optional_string(row.json_key)) {
            if (row.optional_text != nullptr) {
              options.*row.optional_text = std::move(*value);
            } else {
              options.*row.text = std::move(*value);
            }
          }
          break;
        case PlanOptionType::flag:
          if (const auto value = r.optional_boolean(row.json_key)) {
            options.*row.flag = *value;
          }
          break;
      }
    }
    r.finish();
  } catch (const base::JsonError& e) {
    throw InputError(e.what());
  }
  validate(options, PlanOptionNaming::job, where);
}

}  // namespace thermoform::sim
