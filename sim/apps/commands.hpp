#pragma once
// Each thermoform-sim subcommand lives in its own file and registers itself
// on the CLI here; main() only collects them. The callback stores the exit
// code in `exit_code` (0 ok, 2 bad input, 1 internal error).

#include <CLI/CLI.hpp>

namespace thermoform::sim::cli {

void add_plan_command(CLI::App& app, int& exit_code);
void add_bench_command(CLI::App& app, int& exit_code);

}  // namespace thermoform::sim::cli
