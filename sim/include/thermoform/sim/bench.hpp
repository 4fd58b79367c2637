#pragma once
// `thermoform-sim bench`: the paper's truncated cone at several sheet resolutions.

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "thermoform/sim/plan.hpp"
#include "thermoform/sim/simulation_settings.hpp"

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
  double factorization_seconds = 0.0;  ///< wall time in them: with `factorizations`, the cost of one
  double factorization_flops = 0.0;    ///< of the factorisations that succeeded (failed shift trials not)
  int krylov_iterations = 0;           ///< CG iterations of the lagged-factor solve (0 with the direct solve)
  int back_solves = 0;                 ///< solves with an existing factor
  int assemblies = 0;                  ///< gradient and Hessian assemblies (one per Newton iterate)
  int energy_evaluations = 0;          ///< energy-only evaluations (the line search's trials)
  long long plastic_stress_evaluations = 0;  ///< the plastic updates' work (FormingStats)
  double attached_fraction = 0.0;
  bool converged = false;
  long peak_rss_mb = 0;  ///< process peak resident set after this size (getrusage, monotonic)
  // The plan stages after forming (Sec. 4.3, 5); zero when BenchOptions::plan_stages is off.
  PostFormingSummary post_forming;      ///< pockets, vents, vented model and outputs: counts and times
  double pockets_share = 0.0;           ///< post_forming.pockets_seconds / (loading + vacuum seconds)
  double max_area_ratio = 0.0;          ///< largest A'/A of a formed triangle (sets the pattern's passes)
  std::vector<double> pattern_dpi;      ///< one entry per BenchOptions::pattern_dpi
  std::vector<double> pattern_seconds;  ///< compute_pattern() alone, same order
  std::vector<int> pattern_width_px;
  std::vector<int> pattern_passes;
  /// With BenchOptions::write_systems: the files written (each system's matrix, then its
  /// right-hand side) and how many systems the forming solved.
  std::vector<std::filesystem::path> systems_written;
  int systems_solved = 0;
};

/// What run_bench() measures besides the simulation.
struct BenchOptions {
  bool plan_stages = true;                    ///< track air pockets, place vents, cut the vented model
  std::vector<double> pattern_dpi{300, 600};  ///< grid-texture pattern resolutions to time
  /// Newton systems to write, numbered from 1 in the order each size's forming solves them, into
  /// `systems_dir` as Matrix Market files cone-<triangles>-system-<n>.mtx (the lower triangle,
  /// "symmetric") and cone-<triangles>-system-<n>-rhs.mtx: inputs for trying other linear solvers
  /// on the real systems (docs/notes/algebraic-multigrid.md).
  std::vector<int> write_systems;
  std::filesystem::path systems_dir;
};

/// Throws InputError, naming the option, for a pattern resolution outside [10, 2400] dpi, a system
/// number below 1 or a systems directory that is not one. run_bench() checks this first.
void check_bench_options(const BenchOptions& bench);

/// Sheet side cells for about `triangles` triangles on the 110 mm working area:
/// the max triangle area to pass to the mesher (mm^2).
[[nodiscard]] double bench_triangle_area_mm2(int triangles, double working_area_mm = 110.0);

/// Runs the cone (height 30, radii 10 / 20 mm) on the default machine and
/// material from `config_dir` for each target triangle count, calling `on_row`
/// after each size. With `bench.plan_stages` the air-pocket tracker observes
/// the simulation and the plan stages run after it (their files go to a
/// temporary directory that is removed again), then compute_pattern() with
/// the grid texture is timed at each of `bench.pattern_dpi`. Throws
/// InputError when the profiles cannot be read.
std::vector<BenchRow> run_bench(const std::vector<int>& triangle_targets,
                                const std::filesystem::path& config_dir,
                                const std::function<void(const BenchRow&)>& on_row = {},
                                const SimulationSettings& settings = {}, const BenchOptions& bench = {});

/// One factorisation of a sheet system, scalar against vertex blocks
/// (`bench --factorizations-only`).
struct FactorizationRow {
  int triangles = 0;
  int dofs = 0;
  long long scalar_entries = 0;              ///< nonzeros of the scalar L
  long long block_entries = 0;               ///< 9 x the 3 x 3 blocks of the block L
  double scalar_flops = 0.0;                 ///< of one factorisation (PositiveLdlt::factorization_flops)
  double block_flops = 0.0;                  ///< of one factorisation (BlockLdlt::factorization_flops)
  double scalar_ms[2] = {0.0, 0.0};          ///< one factorisation on one and two threads
  double block_ms[2] = {0.0, 0.0};           ///< with the fastest block kernel this processor runs
  double portable_block_ms[2] = {0.0, 0.0};  ///< with the portable block kernel
  double scalar_solve_ms = 0.0;              ///< one back-solve
  double block_solve_ms = 0.0;
  double portable_block_solve_ms = 0.0;
  double solution_difference = 0.0;                  ///< |x_scalar - x_blocks| / |x_scalar|: round-off only
  BlockKernel block_kernel = BlockKernel::portable;  ///< the fastest one, block_ms's
};

/// Per target size, the cone bench's sheet mesh with a random positive
/// definite system on its pattern, factorised `repetitions` times each way.
std::vector<FactorizationRow> run_factorization_bench(
    const std::vector<int>& triangle_targets, const std::filesystem::path& config_dir, int repetitions,
    const std::function<void(const FactorizationRow&)>& on_row = {});
[[nodiscard]] std::string factorization_table_header();
[[nodiscard]] std::string factorization_table_row(const FactorizationRow& row);

/// Distances between the same vertices in two formings, over one region (mm).
struct DistanceSummary {
  int points = 0;
  double max_mm = 0.0;
  double p99_mm = 0.0;
};

/// One forming against a reference forming of the same sheet.
struct FormingDifference {
  DistanceSummary on_model;  ///< attached above the bed: where the pattern's colour lands
  DistanceSummary on_bed;    ///< attached on the bed
  DistanceSummary webs;      ///< compressed or free sheet
  /// Per reference vertex on the model: how far from the vertex's own rest point the tested forming
  /// prints that model point's colour (flat sheet, mm). The pattern's displacement.
  DistanceSummary pattern;
  /// p99 of |thickness difference| over the triangles stretched in the reference (A'/A >= 1), as a
  /// fraction of h0. A compressed triangle is a fold, where h0 A / A' is not a thickness.
  double thickness_p99_of_h0 = 0.0;
  int folded_triangles = 0;        ///< triangles compressed in the reference (A'/A < 1)
  double folded_area_p99 = 0.0;    ///< p99 of |A'/A - A'_ref/A_ref| over them
  double attached_fraction = 0.0;  ///< of the forming under test
  double reference_attached_fraction = 0.0;
};

/// A vent as the accuracy gate compares it: where it opens and the pocket volume it exhausts.
struct VentPoint {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  ///< machine frame
  double pocket_volume_mm3 = 0.0;
};

/// The vents of a forming against those of the reference: each reference vent matched with the
/// nearest tested vent (none tested: infinite).
struct VentDifference {
  int vents = 0;
  int reference_vents = 0;
  double max_moved_mm = 0.0;         ///< the largest distance of a reference vent to its match
  double max_volume_relative = 0.0;  ///< the largest |V - V_ref| / V_ref of a matched pocket
};

[[nodiscard]] VentDifference compare_vents(const std::vector<VentPoint>& tested,
                                           const std::vector<VentPoint>& reference);

/// One size of `bench --compare`: the settings under test against the reference.
struct SolverComparisonRow {
  std::string case_name;  ///< "cone", "dent block", "example tile"
  int triangles = 0;
  double seconds = 0.0;
  double reference_seconds = 0.0;
  int newton_iterations = 0;
  int reference_newton_iterations = 0;
  int factorizations = 0;
  int reference_factorizations = 0;
  bool converged = false;
  bool reference_converged = false;
  FormingDifference difference;
  VentDifference vents;
};

/// The tight reference for `settings`: a direct solve every iteration, a Newton tolerance 100 times
/// tighter and an iteration cap that does not bind, along the default loading path (loading step and
/// pressure ramp of SimulationSettings{}), so a coarser or finer path is measured against the model
/// every plan uses (docs/notes/quasi-static-path-steps.md).
[[nodiscard]] SimulationSettings reference_settings(SimulationSettings settings);

/// Forms each case with `settings` and with reference_settings(settings) on the same sheet mesh and
/// compares them (simulation only, no plan stages): the bench cone at each size, then, with
/// `other_cases`, a block with one 8 mm dent and the example tile (<config_dir>/examples/tile.obj,
/// when there) at the plan's default mesh (2 mm^2), then each of `models` (read as `plan` reads a model
/// by default) at that mesh.
std::vector<SolverComparisonRow> run_solver_comparison(
    const std::vector<int>& triangle_targets, const std::filesystem::path& config_dir,
    const std::function<void(const SolverComparisonRow&)>& on_row = {},
    const SimulationSettings& settings = {}, bool other_cases = true,
    const std::vector<std::filesystem::path>& models = {});

[[nodiscard]] std::string solver_comparison_header();
[[nodiscard]] std::string solver_comparison_row(const SolverComparisonRow& row);

/// The line bench prints before its table: how long a cache line takes from the calling thread
/// to the helper thread's core and back. It tells a virtual machine's states apart: on the AMD
/// EPYC machine of docs/sim.md the 10k cone runs 25-40 % slower when it is 290-430 ns than at
/// 90-145 ns. Empty for one thread.
[[nodiscard]] std::string core_round_trip_line(int threads);

/// The table header and one line per row, aligned, for the terminal and the
/// README; `bench` says which plan-stage columns follow the simulation's.
[[nodiscard]] std::string bench_table_header(const BenchOptions& bench = {});
[[nodiscard]] std::string bench_table_row(const BenchRow& row, const BenchOptions& bench = {});
/// After the table: for each pair of successive sizes, the log-log slopes over the requested sizes
/// (`sizes[k]`, the row's target) of the total time, the factorising time, the factorised flops and the
/// assemblies (#15's growth goal; the flops and assemblies do not move with the machine's load).
/// Empty for fewer than two rows.
[[nodiscard]] std::string bench_growth_lines(const std::vector<int>& sizes,
                                             const std::vector<BenchRow>& rows);

}  // namespace thermoform::sim
