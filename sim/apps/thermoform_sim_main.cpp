// thermoform-sim: offline planning CLI (pattern, vents, calibration).
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <exception>

#include "thermoform/sim/version.hpp"

#include "commands.hpp"

int main(int argc, char** argv)
{
  CLI::App app{"thermoform-sim: plan the color pattern and vents for a thermoformed model"};
  app.set_version_flag("--version", fmt::format("thermoform-sim {}", thermoform::sim::version()));
  app.require_subcommand(0, 1);
  int exit_code = 0;
  thermoform::sim::cli::add_plan_command(app, exit_code);
  thermoform::sim::cli::add_check_command(app, exit_code);
  thermoform::sim::cli::add_bench_command(app, exit_code);
  thermoform::sim::cli::add_calibrate_command(app, exit_code);
  thermoform::sim::cli::add_calibration_mold_command(app, exit_code);
  thermoform::sim::cli::add_kit_plate_command(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Usage errors are bad input too: exit 2 (CLI11's own code for --help is 0).
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    fmt::print(stderr, "thermoform-sim: internal error: {}\n", e.what());
    return 1;
  }
  if (argc == 1) {
    fmt::print("{}", app.help());
  }
  return exit_code;
}
