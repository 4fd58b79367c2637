#include "thermoform/sim/positive_ldlt.hpp"

#include <vector>

namespace thermoform::sim {

bool PositiveLdlt::factorize_positive(const Matrix& a)
{
  // The permutation of SimplicialCholeskyBase::factorize.
  const Eigen::Index size = a.cols();
  CholMatrixType permuted(size, size);
  permuted.selfadjointView<Eigen::Upper>() = a.selfadjointView<Eigen::Lower>().twistedBy(m_P);

  const StorageIndex n = static_cast<StorageIndex>(size);
  const StorageIndex* lp = m_matrix.outerIndexPtr();
  StorageIndex* li = m_matrix.innerIndexPtr();
  double* lx = m_matrix.valuePtr();
  std::vector<double> y(static_cast<std::size_t>(n), 0.0);
  std::vector<StorageIndex> pattern(static_cast<std::size_t>(n));
  std::vector<StorageIndex> tags(static_cast<std::size_t>(n));
  m_diag.resize(n);
  bool positive = true;
  StorageIndex k = 0;
  for (; k < n && positive; ++k) {
    // Pattern of row k of L in topological order, A(:, k) scattered into y.
    y[k] = 0.0;
    StorageIndex top = n;
    tags[k] = k;
    m_nonZerosPerCol[k] = 0;
    for (CholMatrixType::InnerIterator it(permuted, k); it; ++it) {
      StorageIndex i = static_cast<StorageIndex>(it.index());
      if (i <= k) {
        y[i] += it.value();
        StorageIndex len = 0;
        for (; tags[i] != k; i = m_parent[i]) {
          pattern[len++] = i;
          tags[i] = k;
        }
        while (len > 0) {
          pattern[--top] = pattern[--len];
        }
      }
    }
    // Row k of L by a sparse triangular solve, and its pivot.
    double d = y[k] * m_shiftScale + m_shiftOffset;
    y[k] = 0.0;
    for (; top < n; ++top) {
      const StorageIndex i = pattern[top];
      const double yi = y[i];
      y[i] = 0.0;
      const double l_ki = yi / m_diag[i];
      const StorageIndex p2 = lp[i] + m_nonZerosPerCol[i];
      StorageIndex p = lp[i];
      for (; p < p2; ++p) {
        y[li[p]] -= lx[p] * yi;
      }
      d -= l_ki * yi;
      li[p] = k;
      lx[p] = l_ki;
      ++m_nonZerosPerCol[i];
    }
    m_diag[k] = d;
    positive = d > 0.0;  // false for NaN too
  }
  pivots_computed_ = k;
  m_info = positive ? Eigen::Success : Eigen::NumericalIssue;
  m_factorizationIsOk = positive;
  return positive;
}

}  // namespace thermoform::sim
