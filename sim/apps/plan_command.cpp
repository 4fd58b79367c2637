// thermoform-sim plan MODEL --out DIR: the simulation pipeline for one model.
#include <fmt/format.h>

#include <memory>
#include <string>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/formability.hpp"
#include "thermoform/sim/plan.hpp"
#include "thermoform/sim/plan_options.hpp"

#include "commands.hpp"

namespace thermoform::sim::cli {

namespace {

struct PlanCommand {
  PlanRequest request;
  bool quiet = false;
};

int run(const PlanCommand& c)
{
  try {
    int last_percent = -1;
    const PlanReport report = run_plan(c.request, [&](double fraction, std::string_view stage) {
      const int percent = static_cast<int>(fraction * 100.0);
      if (!c.quiet && percent / 10 != last_percent / 10) {
        fmt::print(stderr, "{:3d}% {}\n", percent, stage);
        last_percent = percent;
      }
    });
    if (!c.quiet) {
      fmt::print("{}: attached {:.1f} %, max area ratio {:.2f}, min thickness {:.3f} mm, {}\n",
                 report.summary_path.string(), 100.0 * report.result.attached_fraction,
                 report.result.max_area_ratio, report.result.min_thickness_mm,
                 report.result.converged ? "converged" : "NOT converged");
      for (const std::string& w : report.warnings) {
        fmt::print("warning: {}\n", w);
      }
    }
    return 0;
  } catch (const FormabilityError& e) {
    // An error finding (DIR/formability.json has them all): the same exit as `check`.
    fmt::print(stderr, "{}\n", e.what());
    return 1;
  } catch (const InputError& e) {
    fmt::print(stderr, "{}\n", e.what());
    return 2;
  }
}

/// One command-line option per row of the plan-option table (plan_options.hpp), so the CLI and a
/// job file accept the same options.
void add_plan_options(CLI::App& cmd, PlanOptions& options)
{
  for (const PlanOptionSpec& row : plan_option_table()) {
    const std::string name(row.cli);
    const std::string help(row.help);
    switch (row.type) {
      case PlanOptionType::number:
        if (row.optional_number != nullptr) {
          cmd.add_option_function<double>(
              name, [&options, field = row.optional_number](const double& v) { options.*field = v; }, help);
        } else {
          cmd.add_option(name, options.*row.number, help)->capture_default_str();
        }
        break;
      case PlanOptionType::integer:
        cmd.add_option(name, options.*row.integer, help)->capture_default_str();
        break;
      case PlanOptionType::text:
        if (row.optional_text != nullptr) {
          cmd.add_option_function<std::string>(
              name, [&options, field = row.optional_text](const std::string& v) { options.*field = v; },
              help);
        } else {
          cmd.add_option(name, options.*row.text, help)->capture_default_str();
        }
        break;
      case PlanOptionType::flag:
        cmd.add_flag_callback(
            name, [&options, field = row.flag, value = row.flag_sets] { options.*field = value; }, help);
        break;
    }
  }
}

}  // namespace

void add_plan_command(CLI::App& app, int& exit_code)
{
  auto command = std::make_shared<PlanCommand>();
  PlanRequest& request = command->request;
  CLI::App* cmd = app.add_subcommand("plan",
                                     "simulate forming MODEL and write DIR/summary.json, the formed sheet, "
                                     "air pockets, vents, the vented model and the pattern");
  cmd->add_option("model", request.model_path, "the mold: STL, OBJ, PLY, OFF, glTF (.gltf, .glb) or 3MF")
      ->required();
  add_plan_options(*cmd, request.options);
  cmd->add_option("--config-dir", request.config_dir, "profile directory (default: the installed config)");
  cmd->add_option("--out", request.out_dir, "output directory")->required();
  cmd->add_flag("--quiet", command->quiet, "no progress or summary on the terminal");
  cmd->callback([command, &exit_code] { exit_code = run(*command); });
}

}  // namespace thermoform::sim::cli
