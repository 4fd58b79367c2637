#pragma once
// Where an entry of a compressed column-major sparse matrix keeps its value, and a pattern put
// into one.

#include <Eigen/SparseCore>
#include <algorithm>
#include <vector>

namespace thermoform::sim {

/// Index of entry (row, col) in `m.valuePtr()`, or -1 when the pattern has no such entry.
inline int slot_of(const Eigen::SparseMatrix<double>& m, int row, int col)
{
  const int* begin = m.innerIndexPtr() + m.outerIndexPtr()[col];
  const int* end = m.innerIndexPtr() + m.outerIndexPtr()[col + 1];
  const int* it = std::lower_bound(begin, end, row);
  return it != end && *it == row ? static_cast<int>(it - m.innerIndexPtr()) : -1;
}

/// Makes `m` the rows x cols matrix with the compressed pattern (`outer`, `inner`), every value
/// `value`. Written into the matrix's own arrays: assigning a mapped pattern copies it entry by entry.
inline void set_pattern(Eigen::SparseMatrix<double>& m, Eigen::Index rows, Eigen::Index cols,
                        const std::vector<int>& outer, const std::vector<int>& inner, double value)
{
  m.resize(rows, cols);
  m.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
  std::copy(outer.begin(), outer.end(), m.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), m.innerIndexPtr());
  std::fill_n(m.valuePtr(), inner.size(), value);
}

}  // namespace thermoform::sim
