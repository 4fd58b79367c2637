#pragma once
// Where an entry of a compressed column-major sparse matrix keeps its value.

#include <Eigen/SparseCore>
#include <algorithm>

namespace thermoform::sim {

/// Index of entry (row, col) in `m.valuePtr()`, or -1 when the pattern has no such entry.
inline int slot_of(const Eigen::SparseMatrix<double>& m, int row, int col)
{
  const int* begin = m.innerIndexPtr() + m.outerIndexPtr()[col];
  const int* end = m.innerIndexPtr() + m.outerIndexPtr()[col + 1];
  const int* it = std::lower_bound(begin, end, row);
  return it != end && *it == row ? static_cast<int>(it - m.innerIndexPtr()) : -1;
}

}  // namespace thermoform::sim
