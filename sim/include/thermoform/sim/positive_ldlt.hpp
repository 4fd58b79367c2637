#pragma once
// Eigen's SimplicialLDLT with a numeric factorisation that gives up at the
// first pivot that is not positive. The Newton solver only accepts positive
// definite factorisations and retries with a larger diagonal shift otherwise,
// so the rest of a failed factorisation is wasted work. Where it succeeds the
// factors are Eigen's, bit for bit: same ordering, same arithmetic, same order
// of operations (the loop is Eigen 3.4's factorize_preordered<true>).

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

namespace thermoform::sim {

class PositiveLdlt : public Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> {
 public:
  using Matrix = Eigen::SparseMatrix<double>;

  /// Numeric factorisation of `a` (its lower triangle) after analyzePattern().
  /// True when every pivot of D is positive; false at the first one that is not
  /// (zero, negative or NaN), and then the factors must not be used.
  bool factorize_positive(const Matrix& a);

  /// Pivots computed by the last factorize_positive (all of them on success).
  [[nodiscard]] Eigen::Index pivots_computed() const { return pivots_computed_; }

 private:
  Eigen::Index pivots_computed_ = 0;
};

}  // namespace thermoform::sim
