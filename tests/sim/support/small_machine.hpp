#pragma once
// The small machine the plan CLI tests run on (40 x 40 mm working area, 15 mm draw depth): plans of a
// small cone on it take about half a second.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "support/mold_test_meshes.hpp"

namespace thermoform::sim::testing {

/// Writes DIR/config with machines/test-small.json and the repository's materials; returns DIR/config.
std::filesystem::path write_small_machine_config(const test_meshes::TempDir& dir);

struct SmallPlan {
  int exit_code = -1;
  std::string output;      ///< the CLI's stdout and stderr
  nlohmann::json summary;  ///< DIR/summary.json, null when the plan failed
};

/// `thermoform-sim plan MODEL` on test-small with a coarse sheet (4 mm^2), 50 dpi and no kit, into `out`.
SmallPlan plan_on_small_machine(const std::filesystem::path& config, const std::filesystem::path& model,
                                const std::filesystem::path& out);

}  // namespace thermoform::sim::testing
