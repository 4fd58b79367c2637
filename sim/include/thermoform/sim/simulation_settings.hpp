#pragma once
// The simulation's knobs and the statistics a plan reports, as plain values: what the plan, the
// benchmark and the calibration pass in and get back, without the solver's headers.

#include <array>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string_view>

#include "thermoform/base/enum_names.hpp"

namespace thermoform::sim {

/// The relaxed membrane's default residual stiffness (SimulationSettings::residual_stiffness): the
/// share of Eq. 2 with which the cone's webs converge with the mesh and its 40k fast and tight solves
/// agree; the gate passes only in a window around it (docs/notes/residual-stiffness.md).
inline constexpr double kDefaultResidualStiffness = 1e-4;

/// How the membrane answers compression (docs/sim.md, "The membrane model").
enum class MembraneModel {
  /// The relaxed membrane (tension-field theory, Pipkin's relaxed energy, the
  /// membrane limit of a thin sheet: Le Dret-Raoult): no compressive stress. A
  /// principal direction that would be compressed wrinkles at a scale below the
  /// mesh instead; both: the sheet is slack. Equals Eq. 2 wherever both
  /// principal stresses are tensile. The default.
  relaxed,
  /// Eq. 2 as printed, in compression too: a compressed region can only give
  /// way by buckling, which a membrane without bending does at the mesh scale,
  /// decided by round-off.
  paper,
};
constexpr std::array<base::EnumName<MembraneModel>, 2> enum_names(MembraneModel)
{
  return {{{MembraneModel::relaxed, "relaxed"}, {MembraneModel::paper, "paper"}}};
}

/// How a Newton step's linear system is solved.
enum class LinearSolve {
  /// A fresh LDL^T factorisation of every iteration's Hessian.
  direct,
  /// Conjugate gradients on the current Hessian, preconditioned by the last
  /// factorisation (of an earlier iteration or step), to the Eisenstat-Walker
  /// forcing; a fresh factorisation only when CG stalls or meets negative
  /// curvature.
  lagged_pcg,
};

constexpr std::array<base::EnumName<LinearSolve>, 2> enum_names(LinearSolve)
{
  return {{{LinearSolve::direct, "direct"}, {LinearSolve::lagged_pcg, "lagged_pcg"}}};
}

/// How a Newton system is factorised (docs/sim.md, "The Newton solver").
enum class Factorization {
  /// LDL^T in 3 x 3 blocks, one per vertex: about a third of the scalar time
  /// on the sheet's systems, with its own round-off.
  vertex_blocks,
  /// LDL^T row by row in Eigen's order of operations: the results published
  /// for the paper's membrane, bit for bit.
  scalar,
};

constexpr std::array<base::EnumName<Factorization>, 2> enum_names(Factorization)
{
  return {{{Factorization::vertex_blocks, "vertex_blocks"}, {Factorization::scalar, "scalar"}}};
}

/// How the vertex-block factorisation computes a column's updates of the rows
/// below it (docs/notes/block-factorisation.md, "Fused multiply-adds in AVX2").
enum class BlockKernel {
  /// Eigen's 3 x 3 products at the build's baseline (SSE2 on x86-64): any processor.
  portable,
  /// Fused multiply-adds in AVX2 registers, chosen at run time where the
  /// processor has AVX2 and FMA: about 1.5x faster, with its own round-off.
  avx2_fma,
};

constexpr std::array<base::EnumName<BlockKernel>, 2> enum_names(BlockKernel)
{
  return {{{BlockKernel::portable, "portable"}, {BlockKernel::avx2_fma, "avx2_fma"}}};
}

/// The fastest block kernel this processor runs (the default).
BlockKernel fastest_block_kernel();

/// Thrown by Simulation::run() when the cancel flag was raised.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("simulation cancelled") {}
};

/// Called with the overall fraction done in [0, 1] and the stage name.
using ProgressCallback = std::function<void(double fraction, std::string_view stage)>;

struct SimulationSettings {
  int threads = 2;
  double loading_step_mm = 2.0;       ///< clip descent per loading step once the sheet can touch the mold
  double initial_pressure_pa = 20.0;  ///< first vacuum step; ramped geometrically to the machine maximum
  int pressure_ramp_steps = 16;
  int max_hold_steps = 30;              ///< steps at maximum pressure while vertices still attach
  int idle_hold_steps = 3;              ///< stop holding after this many steps without a new attachment
  double friction_smoothing_mm = 1e-3;  ///< IPC's eps_v as a displacement per step
  double step_fraction =
      0.9;  ///< a free vertex moves at most this fraction of its distance to the mold per update
  double residual_relative = 1e-3;  ///< Newton tolerance relative to the step's force scale
  int max_newton_iterations = 100;
  /// Hinge bending stiffness (N mm) that keeps hoop-compressed regions from
  /// wrinkling at the mesh scale; 0 is the paper's pure membrane.
  double bending_stiffness_n_mm = 0.0;
  /// The relaxed membrane (compressed directions wrinkle below the mesh scale
  /// and carry no stress), or the paper's Eq. 2 in compression too.
  MembraneModel membrane = MembraneModel::relaxed;
  /// The share of Eq. 2 the relaxed membrane keeps where it is wrinkled or slack
  /// (0: the pure tension field). It gives a fold a shape of its own instead of
  /// the one the loading path left (docs/sim.md, "Slack regions").
  double residual_stiffness = kDefaultResidualStiffness;
  /// After the first step at full pressure, a free vertex moving more than this
  /// many sheet thicknesses in one step means a region is blowing up: the hold
  /// stops and keeps the step before (a warning says where).
  double blowup_move_factor = 2.0;
  LinearSolve linear_solve = LinearSolve::direct;
  /// Unset: vertex blocks on the relaxed membrane, scalar on the paper's
  /// (--membrane paper reproduces its published results; see factorization_of).
  std::optional<Factorization> factorization;
  /// Unset: the fastest this processor runs (fastest_block_kernel()).
  std::optional<BlockKernel> block_kernel;
};

/// The block kernel a simulation with these settings uses.
inline BlockKernel block_kernel_of(const SimulationSettings& settings)
{
  return settings.block_kernel.value_or(fastest_block_kernel());
}

/// The residual stiffness a simulation with these settings uses: Eq. 2 keeps all of itself anyway.
constexpr double residual_stiffness_of(const SimulationSettings& settings)
{
  return settings.membrane == MembraneModel::relaxed ? settings.residual_stiffness : 0.0;
}

/// The factorisation a simulation with these settings uses.
constexpr Factorization factorization_of(const SimulationSettings& settings)
{
  return settings.factorization.value_or(
      settings.membrane == MembraneModel::paper ? Factorization::scalar : Factorization::vertex_blocks);
}

/// Per-stage counters for the plan summary and the benchmark.
struct StageStats {
  int steps = 0;
  int newton_iterations = 0;
  int factorizations = 0;
  int krylov_iterations = 0;
  int back_solves = 0;
  int assemblies = 0;          ///< gradient and Hessian over every element
  int energy_evaluations = 0;  ///< energy alone (line-search trials)
  double seconds = 0.0;
  double factorization_seconds = 0.0;  ///< of `seconds`, the numeric factorisations
  double factorization_flops = 0.0;    ///< of the factorisations that succeeded (NewtonStats)
  double max_residual_n = 0.0;         ///< largest final residual of any step
  bool converged = true;               ///< every step's Newton solve converged
  long long distance_queries = 0;
};

/// What a forming reports besides the formed sheet.
struct FormingStats {
  StageStats loading;
  StageStats vacuum;
  bool converged = false;
  double final_residual_n = 0.0;
  double final_pressure_pa = 0.0;
  double attached_fraction = 0.0;  ///< attached / non-clamped vertices
  double max_area_ratio = 0.0;
  double min_thickness_mm = 0.0;
  int area_preserving_fallbacks = 0;         ///< plastic updates that needed the non-area-preserving flow
  long long plastic_stress_evaluations = 0;  ///< membrane stresses the plastic updates computed (their work)
};

}  // namespace thermoform::sim
