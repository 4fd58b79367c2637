// thermoform-sim bench: the truncated cone at several sheet resolutions.
#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "thermoform/sim/bench.hpp"
#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/plan_options.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "commands.hpp"

namespace thermoform::sim::cli {

namespace {

struct BenchCommandOptions {
  std::vector<int> sizes{2500, 10000, 40000};
  std::string config_dir;
  SimulationSettings settings;
  thermoform::sim::BenchOptions bench;
  bool no_plan_stages = false;
  bool compare = false;
  bool factorizations_only = false;
  int repetitions = 20;
  std::vector<std::string> compare_models;
};

// The plan's own check of a model number, so that bench and plan accept the same values (CLI11's
// Range lets nan through).
CLI::Validator as_in_plan(std::string_view cli)
{
  return CLI::Validator(
      [cli](const std::string& text) { return plan_number_problem(cli, std::strtod(text.c_str(), nullptr)); },
      "as plan");
}

}  // namespace

void add_bench_command(CLI::App& app, int& exit_code)
{
  auto options = std::make_shared<BenchCommandOptions>();
  CLI::App* cmd = app.add_subcommand("bench", "time the truncated cone at about 2.5k, 10k and 40k triangles");
  cmd->add_option("--sizes", options->sizes, "target triangle counts")->delimiter(',')->capture_default_str();
  cmd->add_option("--config-dir", options->config_dir, "profile directory (default: the installed config)");
  cmd->add_option("--threads", options->settings.threads, "assembly threads")->capture_default_str();
  cmd->add_option("--loading-step-mm", options->settings.loading_step_mm, "clip descent per loading step")
      ->capture_default_str();
  cmd->add_option("--pressure-steps", options->settings.pressure_ramp_steps, "steps of the pressure ramp")
      ->capture_default_str();
  cmd->add_option("--residual-relative", options->settings.residual_relative,
                  "Newton tolerance relative to the force scale")
      ->capture_default_str();
  cmd->add_option("--step-fraction", options->settings.step_fraction,
                  "loading: max move as a fraction of the distance to the mold")
      ->capture_default_str();
  cmd->add_option("--max-newton-iterations", options->settings.max_newton_iterations,
                  "Newton iterations per quasi-static step before it stops unconverged")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--bending-stiffness", options->settings.bending_stiffness_n_mm,
                  "experimental hinge bending stiffness, N mm (0: a pure membrane)")
      ->check(as_in_plan("--bending-stiffness"))
      ->capture_default_str();
  add_enum_option<MembraneModel>(
      cmd, "--membrane", &options->settings.membrane,
      "membrane model: relaxed (no compressive stress) or paper (Eq. 2 in compression too)")
      ->default_str("relaxed");
  cmd->add_option("--residual-stiffness", options->settings.residual_stiffness,
                  "share of Eq. 2 the relaxed membrane keeps where it is wrinkled or slack (0: the pure "
                  "tension field)")
      ->check(as_in_plan("--residual-stiffness"))
      ->capture_default_str();
  add_enum_option<LinearSolve>(
      cmd, "--linear-solve", &options->settings.linear_solve,
      "Newton's linear solve: direct (a factorisation per iteration) or lagged_pcg (CG "
      "preconditioned by the last factorisation)")
      ->default_str("direct");
  add_enum_option<Factorization>(
      cmd, "--factorization", &options->settings.factorization,
      "the Newton systems' factorisation: vertex_blocks (3 x 3 blocks) or scalar (row "
      "by row); default vertex_blocks on the relaxed membrane, scalar on the paper's");
  add_enum_option<BlockKernel>(
      cmd, "--block-kernel", &options->settings.block_kernel,
      "the vertex blocks' column updates: portable (Eigen, any processor) or avx2_fma; "
      "default the fastest this processor runs");
  CLI::Option* compare =
      cmd->add_flag("--compare", options->compare,
                    "form each size also with the tight reference (direct solve, tolerance / 100, no binding "
                    "iteration cap) and print how far the formed sheets are apart");
  cmd->add_option(
         "--compare-model", options->compare_models,
         "with --compare: also this model file (mm, +Z up, as plan reads it by default), at the plan's "
         "default mesh")
      ->check(CLI::ExistingFile);
  CLI::Option* factorizations_only = cmd->add_flag(
      "--factorizations-only", options->factorizations_only,
      "time one factorisation, scalar against vertex blocks, of a random positive definite system "
      "on each size's sheet mesh (no forming)");
  cmd->add_option("--repetitions", options->repetitions,
                  "with --factorizations-only: factorisations per kind")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--no-plan-stages", options->no_plan_stages,
                "time the simulation only (no air pockets, vents, vented model or pattern)");
  cmd->add_option("--pattern-dpi", options->bench.pattern_dpi, "pattern resolutions to time")
      ->delimiter(',')
      ->capture_default_str();
  CLI::Option* write_systems =
      cmd->add_option("--write-systems", options->bench.write_systems,
                      "write these Newton systems of each size's forming (numbered from 1 in the order "
                      "solved) as Matrix Market files into --systems-dir")
          ->delimiter(',');
  CLI::Option* systems_dir =
      cmd->add_option("--systems-dir", options->bench.systems_dir, "directory for --write-systems");
  write_systems->needs(systems_dir);
  systems_dir->needs(write_systems);
  // Only the timed forming writes them.
  write_systems->excludes(compare);
  write_systems->excludes(factorizations_only);
  cmd->callback([options, &exit_code] {
    try {
      options->bench.plan_stages = !options->no_plan_stages;
      const BenchOptions bench = options->bench;
      check_bench_options(bench);
      const std::filesystem::path config =
          options->config_dir.empty() ? default_config_dir() : std::filesystem::path(options->config_dir);
      fmt::print("{}", core_round_trip_line(options->settings.threads));
      if (options->factorizations_only) {
        fmt::print("{}", factorization_table_header());
        std::fflush(stdout);
        run_factorization_bench(options->sizes, config, options->repetitions,
                                [](const FactorizationRow& row) {
                                  fmt::print("{}", factorization_table_row(row));
                                  std::fflush(stdout);
                                });
        exit_code = 0;
        return;
      }
      if (options->compare) {
        fmt::print("{}", solver_comparison_header());
        std::fflush(stdout);
        run_solver_comparison(options->sizes, config,
                              [](const SolverComparisonRow& row) {
                                fmt::print("{}", solver_comparison_row(row));
                                std::fflush(stdout);
                              },
                              options->settings, true,
                              {options->compare_models.begin(), options->compare_models.end()});
        exit_code = 0;
        return;
      }
      fmt::print("{}", bench_table_header(bench));
      std::fflush(stdout);
      const std::vector<BenchRow> rows = run_bench(
          options->sizes, config,
          [&bench](const BenchRow& row) {
            fmt::print("{}", bench_table_row(row, bench));
            for (const std::filesystem::path& written : row.systems_written) {
              fmt::print(stderr, "wrote {}\n", written.string());
            }
            if (2 * bench.write_systems.size() > row.systems_written.size()) {
              fmt::print(stderr, "--write-systems: the {}-triangle forming solved only {} systems\n",
                         row.triangles, row.systems_solved);
            }
            std::fflush(stdout);
          },
          options->settings, bench);
      fmt::print("{}", bench_growth_lines(options->sizes, rows));
      exit_code = 0;
    } catch (const InputError& e) {
      fmt::print(stderr, "{}\n", e.what());
      exit_code = 2;
    }
  });
}

}  // namespace thermoform::sim::cli
