#pragma once
// The two factorisations timed on the same sheet system: what `bench
// --factorizations-only` prints (docs/notes/block-factorisation.md).

#include <Eigen/SparseCore>

#include "thermoform/sim/bench.hpp"

#include "energies/energy.hpp"

namespace thermoform::sim {

/// A symmetric positive definite system with the pattern of the sheet's
/// Hessian: a random positive semidefinite 9 x 9 block per triangle (rank 6,
/// as a membrane element's) plus `diagonal` on every dof. Only the lower
/// triangle when `lower_only`.
[[nodiscard]] Eigen::SparseMatrix<double> random_sheet_system(const Triangles& triangles, int vertex_count,
                                                              double diagonal, unsigned seed,
                                                              bool lower_only = false);

/// Times PositiveLdlt and BlockLdlt (its fastest kernel, and the portable one)
/// alternately on `a`, `repetitions` times each, on one and two threads, and
/// one back-solve each.
[[nodiscard]] FactorizationRow time_factorizations(const Eigen::SparseMatrix<double>& a, int repetitions);

}  // namespace thermoform::sim
