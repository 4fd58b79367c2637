#pragma once
// Subcommands of thermoform-sim, one file each; main() only registers them.

#include <CLI/CLI.hpp>

namespace thermoform::sim_cli {

/// `calibrate`: fit sigma0 and K from a forming over the cone. Sets exit_code when run.
void add_calibrate_command(CLI::App& app, int& exit_code);
/// `calibration-mold`: write the printable truncated cone. Sets exit_code when run.
void add_calibration_mold_command(CLI::App& app, int& exit_code);

}  // namespace thermoform::sim_cli
