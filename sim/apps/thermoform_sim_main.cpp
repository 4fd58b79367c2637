// thermoform-sim: offline planning CLI (pattern, vents, calibration).
#include <fmt/format.h>

#include <CLI/CLI.hpp>

#include "thermoform/sim/version.hpp"

#include "commands.hpp"

int main(int argc, char** argv)
{
  CLI::App app{"thermoform-sim: plan the color pattern and vents for a thermoformed model"};
  app.set_version_flag("--version", fmt::format("thermoform-sim {}", thermoform::sim::version()));
  app.require_subcommand(0, 1);
  int exit_code = 0;
  thermoform::sim_cli::add_calibrate_command(app, exit_code);
  thermoform::sim_cli::add_calibration_mold_command(app, exit_code);
  CLI11_PARSE(app, argc, argv);
  if (argc == 1) {
    fmt::print("{}", app.help());
  }
  return exit_code;
}
