#pragma once
// `thermoform-sim bench`: the paper's truncated cone at several sheet resolutions.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "thermoform/sim/simulation.hpp"

namespace thermoform::sim {

struct BenchRow {
  int triangles = 0;
  double setup_seconds = 0.0;  ///< mold, distance tree and sheet mesh
  double loading_seconds = 0.0;
  double vacuum_seconds = 0.0;
  double total_seconds = 0.0;
  int loading_iterations = 0;
  int vacuum_iterations = 0;
  int factorizations = 0;
  double attached_fraction = 0.0;
  bool converged = false;
  long peak_rss_mb = 0;  ///< process peak resident set after this size (getrusage, monotonic)
};

/// Sheet side cells for about `triangles` triangles on the 110 mm working area:
/// the max triangle area to pass to the mesher (mm^2).
[[nodiscard]] double bench_triangle_area_mm2(int triangles, double working_area_mm = 110.0);

/// Runs the cone (height 30, radii 10 / 20 mm) on the default machine and
/// material from `config_dir` for each target triangle count, calling `on_row`
/// after each size. Throws InputError when the profiles cannot be read.
std::vector<BenchRow> run_bench(const std::vector<int>& triangle_targets,
                                const std::filesystem::path& config_dir,
                                const std::function<void(const BenchRow&)>& on_row = {},
                                const SimulationSettings& settings = {});

/// The table header and one line per row, aligned, for the terminal and the README.
[[nodiscard]] std::string bench_table_header();
[[nodiscard]] std::string bench_table_row(const BenchRow& row);

}  // namespace thermoform::sim
