#pragma once
// Runs the built thermoform-sim with arguments, as a user's shell would, for the CLI tests.

#include <string>

namespace thermoform::sim::testing {

struct CliRun {
  int exit_code = -1;  ///< -1 when it did not exit normally
  std::string output;  ///< stdout and stderr, merged
};

/// `thermoform-sim ARGUMENTS 2>&1` from the build tree.
CliRun run_sim_cli(const std::string& arguments);

}  // namespace thermoform::sim::testing
