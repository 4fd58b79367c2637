#pragma once
// Newton's method on the sum of the energy terms: per-element PSD Hessians,
// a sparse LDL^T with the symbolic analysis done once, a backtracking line
// search on the total energy, convergence on the force residual.

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <optional>
#include <vector>

#include "thermoform/sim/simulation_settings.hpp"

#include "energies/bending_energy.hpp"
#include "energies/energy.hpp"
#include "solver/block_ldlt.hpp"
#include "solver/positive_ldlt.hpp"

namespace thermoform::sim {

struct NewtonSettings {
  int max_iterations = 50;
  double residual_tolerance_n = 1e-8;  ///< converged when every free vertex's net force is below this (N)
  double armijo = 1e-4;
  int max_line_search = 30;
  int threads = 2;
  LinearSolve linear_solve = LinearSolve::direct;
  int max_krylov_iterations = 4;  ///< CG iterations before a lagged factor counts as stale
  double max_forcing = 0.1;       ///< Eisenstat-Walker forcing term's upper bound
  Factorization factorization = Factorization::vertex_blocks;
  BlockKernel block_kernel = fastest_block_kernel();
};

struct NewtonStats {
  bool converged = false;
  int iterations = 0;          ///< Newton updates taken
  int factorizations = 0;      ///< numeric LDL^T factorisations, including regularised retries
  double residual_n = 0.0;     ///< max net force on a free vertex at exit (N)
  double energy = 0.0;         ///< energy of the elements with a free corner at exit (N mm)
  int analyses = 0;            ///< symbolic analyses in this solve (0 or 1: when the free set changed)
  int krylov_iterations = 0;   ///< CG iterations (each one Hessian product and one back-solve)
  int back_solves = 0;         ///< solves with an existing factor (direct steps and CG preconditioning)
  int assemblies = 0;          ///< gradient and Hessian assembled over every element (one per iterate)
  int energy_evaluations = 0;  ///< energy alone over every element (the line search's trial points)
  double factorization_seconds = 0.0;  ///< wall time in numeric factorisations
  /// Floating-point operations of the factorisations that succeeded (failed shift trials stop
  /// early and are not counted): the machine-independent work behind factorization_seconds.
  double factorization_flops = 0.0;
};

/// Bounds the step length along a search direction (e.g. so that no vertex can
/// tunnel through the mold).
class StepLimiter {
 public:
  virtual ~StepLimiter() = default;
  /// Largest alpha in (0, 1] allowed for the step x + alpha * direction.
  virtual double max_step(const Positions3& x, const Positions3& direction,
                          const std::vector<char>& fixed) = 0;
};

/// Sees every accepted Newton iterate and may fix vertices (e.g. attach them
/// to the mold). Returns true when it changed `x` or `fixed`.
class IterateHook {
 public:
  virtual ~IterateHook() = default;
  virtual bool after_iterate(const Positions3& previous, Positions3& x, std::vector<char>& fixed) = 0;
};

/// Sees every Newton system whose step a solve takes (`bench --write-systems`): the matrix as it
/// was factorised (its lower triangle, the rows of fixed vertices identity, the diagonal shift
/// included) and the right-hand side, minus the gradient.
class SystemObserver {
 public:
  virtual ~SystemObserver() = default;
  virtual void on_system(const Eigen::SparseMatrix<double>& lower, const Eigen::VectorXd& rhs) = 0;
};

/// One solver per sheet mesh. The system holds the vertices free at the start
/// of a solve; its sparsity pattern and symbolic factorisation are computed
/// when that set changes (once per quasi-static step at most) and reused by
/// every factorisation until then.
class NewtonSolver {
 public:
  NewtonSolver(const Triangles& triangles, int vertex_count, NewtonSettings settings);

  /// Minimises the sum of `triangle_terms` and `vertex_terms` over the vertices
  /// with fixed[v] == 0, starting from and updating `x` (mm). Stops when the
  /// force residual is below the tolerance or after max_iterations.
  NewtonStats solve(Positions3& x, std::vector<char>& fixed,
                    const std::vector<TriangleEnergy*>& triangle_terms,
                    const std::vector<VertexEnergy*>& vertex_terms, StepLimiter* limiter = nullptr,
                    IterateHook* hook = nullptr);

  /// Adds a hinge bending term to every following solve (null: none). The
  /// sparsity pattern then also couples the two vertices opposite each edge.
  void set_bending(const BendingEnergy* bending);

  /// Every following solve shows its systems to `observer` (null: none; not owned).
  void set_system_observer(SystemObserver* observer) { system_observer_ = observer; }

  [[nodiscard]] const NewtonSettings& settings() const { return settings_; }
  /// Settings may change between solves (e.g. the tolerance per step).
  NewtonSettings& settings() { return settings_; }

 private:
  double evaluate(const Positions3& x, const std::vector<char>& fixed, Derivatives what);
  void rebuild(const std::vector<char>& fixed);
  /// With lagged PCG, a pattern (and the factor held on it) stays while the
  /// free set only shrinks a little: newly fixed rows become identity rows.
  [[nodiscard]] bool keeps_pattern(const std::vector<char>& fixed) const;
  double max_residual(const std::vector<char>& fixed) const;
  // The held factorisation, vertex blocks or scalar (settings_.factorization).
  void analyze_factor();
  bool factorize(NewtonStats& stats);
  void back_solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) const;
  void apply_fixed(const std::vector<char>& fixed, double shift);
  /// Factorises the assembled Hessian plus the smallest diagonal shift of the
  /// climb that works and leaves the step in step_. Returns that shift, or
  /// nothing when none does.
  std::optional<double> factorize_shifted(const std::vector<char>& fixed, const Eigen::VectorXd& rhs,
                                          double base, double mean_diagonal, bool first_iteration,
                                          NewtonStats& stats);
  bool try_shift(const std::vector<char>& fixed, const Eigen::VectorXd& rhs, double shift,
                 NewtonStats& stats);
  /// CG on the assembled Hessian (fixed rows filtered out) preconditioned by
  /// the held factor, to |r| <= forcing |rhs|. Leaves the step in step_; false
  /// when it needs more than max_krylov_iterations or meets negative curvature.
  bool lagged_pcg(const std::vector<char>& fixed, const Eigen::VectorXd& rhs, double forcing,
                  NewtonStats& stats);

  const Triangles& triangles_;
  int vertex_count_;
  NewtonSettings settings_;
  const std::vector<TriangleEnergy*>* triangle_terms_ = nullptr;
  const std::vector<VertexEnergy*>* vertex_terms_ = nullptr;
  SystemObserver* system_observer_ = nullptr;

  Eigen::SparseMatrix<double> hessian_;  // its lower triangle: what the factorisations read
  /// Per element, the entries of its N x N Hessian that land in the matrix (in the lower triangle,
  /// no fixed dof), in row-major order: so adding them needs no test per entry. The entries are
  /// kept in two parts, the value indices below `split` and from it, so that two threads can add
  /// into the two halves of the matrix, each value's terms in the same order as on one.
  class ElementScatter {
   public:
    /// `slots(e, out)` writes the value index of each entry of element e's Hessian, or -1, into
    /// out[n * c + r] (column-major n x n).
    template <class Slots>
    void build(Eigen::Index elements, int n, const Slots& slots, int split);
    /// Adds element e's Hessian (`local`, column-major n x n) into `values`, its entries of `part`.
    void add(Eigen::Index e, const double* local, double* values, int part) const;

   private:
    struct Entry {
      int entry;  // index into the column-major element matrix
      int slot;
    };
    std::vector<int> start_[2];
    std::vector<Entry> entries_[2];
  };
  int scatter_split_ = 0;  // the value index where the second part of the Hessian's values starts
  // Hessian values below which a second thread costs the scatter more than it saves.
  static constexpr Eigen::Index kParallelScatterMinValues = 100000;
  ElementScatter triangle_scatter_;
  std::vector<int> vertex_slots_;  // per vertex 9 value indices
  const BendingEnergy* bending_ = nullptr;
  ElementScatter hinge_scatter_;
  std::vector<double> hinge_value_;
  std::vector<Vector12d> hinge_gradient_;
  std::vector<Matrix12d> hinge_hessian_;
  std::vector<int> diagonal_slots_;  // per dof
  std::vector<int> slot_row_;        // per nonzero, its row
  std::vector<int> slot_col_;
  std::vector<int> row_vertex_;      // per system row, its vertex
  std::vector<int> dof_index_;       // per vertex dof, its system row or -1 (fixed)
  std::vector<char> pattern_fixed_;  // the fixed set the pattern was built for
  int analyses_ = 0;
  std::vector<double> assembled_;
  Eigen::VectorXd step_;
  Eigen::VectorXd trial_step_;
  int climb_hint_ = 0;  // shift index the last solve's first iteration needed
  Positions3 previous_;
  PositiveLdlt ldlt_;
  BlockLdlt block_ldlt_;
  bool factor_held_ = false;  // the factorisation in use holds a positive factor of this pattern
  Eigen::VectorXd pcg_r_, pcg_z_, pcg_p_, pcg_q_;

  std::vector<double> triangle_value_;
  std::vector<Vector9d> triangle_gradient_;
  std::vector<Matrix9d> triangle_hessian_;
  std::vector<double> vertex_value_;
  std::vector<Eigen::Vector3d> vertex_gradient_;
  std::vector<Eigen::Matrix3d> vertex_hessian_;
  Eigen::VectorXd gradient_;
};

}  // namespace thermoform::sim
