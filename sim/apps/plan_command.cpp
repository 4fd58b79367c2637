// thermoform-sim plan MODEL --out DIR: the simulation pipeline for one model.
#include <fmt/format.h>

#include <cmath>
#include <memory>
#include <string>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/plan.hpp"
#include "thermoform/sim/texture.hpp"

#include "commands.hpp"

namespace thermoform::sim::cli {

namespace {

struct PlanOptions {
  std::string model;
  std::string material = "pe-1mm";
  std::string machine = "paper-former";
  std::string units = "mm";
  double fit_mm = 0.0;
  std::string up = "z";
  double max_triangle_area_mm2 = 2.0;
  double bending_stiffness_n_mm = 0.0;
  bool tension_field = false;
  std::string out;
  std::string config_dir;
  bool quiet = false;
  // The pattern and vent stages (pattern_plan.hpp).
  double vent_threshold_mm3 = 1.0;
  bool no_vents = false;
  std::string texture;
  std::string color;
  bool grid_texture = false;
  double dpi = 300.0;
  bool no_color_compensation = false;
};

int run(const PlanOptions& o)
{
  PlanRequest request;
  request.model_path = o.model;
  request.material = o.material;
  request.machine = o.machine;
  request.load.units = o.units;
  if (o.fit_mm != 0.0) {
    request.load.fit_mm = o.fit_mm;
  }
  if (o.up.size() != 1) {
    fmt::print(stderr, "--up: must be z or y, not '{}'\n", o.up);
    return 2;
  }
  request.load.up = o.up[0];
  request.max_triangle_area_mm2 = o.max_triangle_area_mm2;
  if (!(o.bending_stiffness_n_mm >= 0.0) || !std::isfinite(o.bending_stiffness_n_mm)) {
    fmt::print(stderr, "--bending-stiffness {}: must be a finite number >= 0 (N mm)\n",
               o.bending_stiffness_n_mm);
    return 2;
  }
  request.settings.bending_stiffness_n_mm = o.bending_stiffness_n_mm;
  if (o.tension_field) {
    request.settings.compression = CompressionModel::tension_field;
  }
  request.out_dir = o.out;
  request.config_dir = o.config_dir;
  request.pattern.vent_threshold_mm3 = o.vent_threshold_mm3;
  request.pattern.vents = !o.no_vents;
  request.pattern.texture.texture_path = o.texture;
  request.pattern.texture.grid = o.grid_texture;
  request.pattern.pattern.dpi = o.dpi;
  request.pattern.pattern.compensate = !o.no_color_compensation;
  try {
    if (!o.color.empty()) {
      request.pattern.texture.color = parse_color(o.color);
    }
    int last_percent = -1;
    const PlanReport report = run_plan(request, [&](double fraction, std::string_view stage) {
      const int percent = static_cast<int>(fraction * 100.0);
      if (!o.quiet && percent / 10 != last_percent / 10) {
        fmt::print(stderr, "{:3d}% {}\n", percent, stage);
        last_percent = percent;
      }
    });
    if (!o.quiet) {
      fmt::print("{}: attached {:.1f} %, max area ratio {:.2f}, min thickness {:.3f} mm, {}\n",
                 report.summary_path.string(), 100.0 * report.result.attached_fraction,
                 report.result.max_area_ratio, report.result.min_thickness_mm,
                 report.result.converged ? "converged" : "NOT converged");
      for (const std::string& w : report.warnings) {
        fmt::print("warning: {}\n", w);
      }
    }
    return 0;
  } catch (const InputError& e) {
    fmt::print(stderr, "{}\n", e.what());
    return 2;
  }
}

}  // namespace

void add_plan_command(CLI::App& app, int& exit_code)
{
  auto options = std::make_shared<PlanOptions>();
  CLI::App* cmd = app.add_subcommand("plan",
                                     "simulate forming MODEL and write DIR/summary.json, the formed sheet, "
                                     "air pockets, vents, the vented model and the pattern");
  cmd->add_option("model", options->model, "the mold: STL, OBJ, PLY or OFF")->required();
  cmd->add_option("--material", options->material, "material profile name or path")->capture_default_str();
  cmd->add_option("--machine", options->machine, "machine profile name or path")->capture_default_str();
  cmd->add_option("--units", options->units, "unit of the model's coordinates: mm, cm, m, in")
      ->capture_default_str();
  cmd->add_option("--fit-mm", options->fit_mm, "scale so the larger horizontal extent is this many mm");
  cmd->add_option("--up", options->up, "the model's up axis: z or y")->capture_default_str();
  cmd->add_option("--bending-stiffness", options->bending_stiffness_n_mm,
                  "experimental: hinge bending stiffness in N mm (0: the paper's pure membrane; docs/sim.md)")
      ->capture_default_str();
  cmd->add_flag(
      "--tension-field", options->tension_field,
      "experimental: the membrane carries no compressive stress, compressed directions wrinkle below "
      "the mesh scale (docs/sim.md)");
  cmd->add_option("--max-triangle-area", options->max_triangle_area_mm2, "sheet mesh bound in mm^2")
      ->capture_default_str();
  cmd->add_option("--config-dir", options->config_dir, "profile directory (default: the installed config)");
  cmd->add_option("--out", options->out, "output directory")->required();
  cmd->add_flag("--quiet", options->quiet, "no progress or summary on the terminal");
  cmd->add_option("--vent-threshold-mm3", options->vent_threshold_mm3,
                  "air pockets below this volume merge into their parents or are dropped")
      ->capture_default_str();
  cmd->add_flag("--no-vents", options->no_vents, "do not cut vents (no DIR/vented_model.stl)");
  cmd->add_option("--texture", options->texture, "PNG or JPEG texture, overrides the model's material");
  cmd->add_option("--color", options->color, "solid color #rrggbb or r,g,b (0..255) instead of a texture");
  cmd->add_flag("--grid-texture", options->grid_texture, "a calibration grid instead of a texture");
  cmd->add_option("--dpi", options->dpi, "pattern resolution")->capture_default_str();
  cmd->add_flag("--no-color-compensation", options->no_color_compensation,
                "do not scale pigment density by the sheet's stretch");
  cmd->callback([options, &exit_code] { exit_code = run(*options); });
}

}  // namespace thermoform::sim::cli
