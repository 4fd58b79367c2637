#pragma once
// Eigen's SimplicialLDLT with a numeric factorisation that gives up at the
// first pivot that is not positive, and that uses two threads on large
// matrices. The Newton solver only accepts positive definite factorisations
// and retries with a larger diagonal shift otherwise, so the rest of a failed
// factorisation is wasted work. Where it succeeds the factors are Eigen's,
// bit for bit: same ordering, same arithmetic, same order of operations (the
// row loop is Eigen 3.4's factorize_preordered<true>).
//
// Two threads: rows of L in disjoint subtrees of the elimination tree do not
// read each other's columns, so two groups of subtrees are factorised at the
// same time, each in increasing row order, then the rows above them (the top
// separator). Every column then receives its entries in the serial order.

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <array>
#include <atomic>
#include <vector>

#include "solver/tree_split.hpp"

namespace thermoform::sim {

class PositiveLdlt : public Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> {
 public:
  using Matrix = Eigen::SparseMatrix<double>;

  /// Symbolic analysis of `a`'s lower triangle (analyzePattern) and the split
  /// of the elimination tree for `threads` (1 or 2) threads. Matrices with less
  /// work than `parallel_min_work` (flops of the factorisation, about) stay serial.
  void analyze(const Matrix& a, int threads, double parallel_min_work = 2e6);

  /// Numeric factorisation of `a` (its lower triangle) after analyze().
  /// True when every pivot of D is positive; false as soon as one is not
  /// (zero, negative or NaN), and then the factors must not be used.
  bool factorize_positive(const Matrix& a);

  /// Floating-point operations of one complete factorisation: a column of c
  /// entries takes 2m + 3 for its m-th entry (m multiply-adds, the division, D's
  /// update), c (c + 2) in all.
  [[nodiscard]] double factorization_flops() const { return flops_; }
  /// Pivots computed by the last factorize_positive (all of them on success).
  [[nodiscard]] Eigen::Index pivots_computed() const { return pivots_computed_; }
  /// Whether factorize_positive runs on two threads for this pattern.
  [[nodiscard]] bool parallel() const { return split_.parallel(); }

 private:
  struct Workspace {
    std::vector<double> y;
    std::vector<StorageIndex> pattern;
    std::vector<StorageIndex> tags;
  };
  /// Factorises `rows` (increasing) of L; false at the first non-positive pivot
  /// or once `stop` is set. Counts the pivots it computed in `computed`.
  bool factorize_rows(const CholMatrixType& permuted, const std::vector<int>* rows, Workspace& ws,
                      const std::atomic<bool>* stop, Eigen::Index& computed);

  Eigen::Index pivots_computed_ = 0;
  double flops_ = 0.0;
  CholMatrixType permuted_;  // a's upper triangle in the fill-reducing order
  TreeSplit split_;
  std::array<Workspace, 2> workspace_;
};

}  // namespace thermoform::sim
