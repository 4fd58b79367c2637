#include "solver/positive_ldlt.hpp"

#include <algorithm>
#include <atomic>

namespace thermoform::sim {

void PositiveLdlt::analyze(const Matrix& a, int threads, double parallel_min_work)
{
  analyzePattern(a);
  const Eigen::Index n = a.rows();
  flops_ = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double count = m_nonZerosPerCol[i];
    flops_ += count * (count + 2.0);
  }
  for (Workspace& ws : workspace_) {
    ws.y.assign(static_cast<std::size_t>(n), 0.0);
    ws.pattern.resize(static_cast<std::size_t>(n));
    ws.tags.resize(static_cast<std::size_t>(n));
  }
  split_ = TreeSplit{};
  if (threads < 2 || n == 0) {
    return;
  }
  // Work of column i is about count_i^2 flops.
  std::vector<double> work(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const double count = m_nonZerosPerCol[i];
    work[static_cast<std::size_t>(i)] = count * count;
  }
  split_ = split_elimination_tree(m_parent.data(), work, parallel_min_work);
}

bool PositiveLdlt::factorize_rows(const CholMatrixType& permuted, const std::vector<int>* rows, Workspace& ws,
                                  const std::atomic<bool>* stop, Eigen::Index& computed)
{
  const StorageIndex n = static_cast<StorageIndex>(permuted.rows());
  // No two of these alias; saying so lets the compiler keep values in registers.
  const StorageIndex* __restrict lp = m_matrix.outerIndexPtr();
  StorageIndex* __restrict li = m_matrix.innerIndexPtr();
  double* __restrict lx = m_matrix.valuePtr();
  double* __restrict y = ws.y.data();
  StorageIndex* __restrict pattern = ws.pattern.data();
  StorageIndex* __restrict tags = ws.tags.data();
  StorageIndex* __restrict column_counts = m_nonZerosPerCol.data();
  double* __restrict diagonal = m_diag.data();
  const StorageIndex* __restrict parent = m_parent.data();
  const StorageIndex count = rows != nullptr ? static_cast<StorageIndex>(rows->size()) : n;
  for (StorageIndex r = 0; r < count; ++r) {
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) {
      return false;
    }
    const StorageIndex k = rows != nullptr ? (*rows)[static_cast<std::size_t>(r)] : r;
    // Pattern of row k of L in topological order, A(:, k) scattered into y.
    y[k] = 0.0;
    StorageIndex top = n;
    tags[k] = k;
    column_counts[k] = 0;
    for (CholMatrixType::InnerIterator it(permuted, k); it; ++it) {
      StorageIndex i = static_cast<StorageIndex>(it.index());
      if (i <= k) {
        y[i] += it.value();
        StorageIndex len = 0;
        for (; tags[i] != k; i = parent[i]) {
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
      const double l_ki = yi / diagonal[i];
      const StorageIndex p2 = lp[i] + column_counts[i];
      StorageIndex p = lp[i];
      for (; p < p2; ++p) {
        y[li[p]] -= lx[p] * yi;
      }
      d -= l_ki * yi;
      li[p] = k;
      lx[p] = l_ki;
      ++column_counts[i];
    }
    diagonal[k] = d;
    ++computed;
    if (!(d > 0.0)) {  // NaN too
      return false;
    }
  }
  return true;
}

bool PositiveLdlt::factorize_positive(const Matrix& a)
{
  // The permutation of SimplicialCholeskyBase::factorize.
  // Kept between factorisations: the pattern, hence its storage, only changes with analyze().
  const Eigen::Index size = a.cols();
  permuted_.selfadjointView<Eigen::Upper>() = a.selfadjointView<Eigen::Lower>().twistedBy(m_P);
  const CholMatrixType& permuted = permuted_;
  m_diag.resize(size);
  if (workspace_[0].y.size() != static_cast<std::size_t>(size)) {
    analyze(a, 1);  // analyzePattern() alone: factorise serially
  }
  for (Workspace& ws : workspace_) {
    // A factorisation that stopped early leaves tags of rows it did not reach;
    // tags only need to differ from the row being computed, so -1 is safe.
    std::fill(ws.tags.begin(), ws.tags.end(), -1);
  }
  bool positive = false;
  if (!parallel()) {
    Eigen::Index computed = 0;
    positive = factorize_rows(permuted, nullptr, workspace_[0], nullptr, computed);
    pivots_computed_ = computed;
  } else {
    positive = factorize_split(
        true, false, pivots_computed_,
        [&](int g, const std::atomic<bool>* stop, Eigen::Index& computed) {
          return factorize_rows(permuted, &split_.group_rows[static_cast<std::size_t>(g)],
                                workspace_[static_cast<std::size_t>(g)], stop, computed);
        },
        [&](int /*part: 0*/, int /*parts: 1*/, const std::atomic<bool>* /*stop*/, Eigen::Index& computed) {
          return factorize_rows(permuted, &split_.top_rows, workspace_[0], nullptr, computed);
        });
  }
  m_info = positive ? Eigen::Success : Eigen::NumericalIssue;
  m_factorizationIsOk = positive;
  return positive;
}

}  // namespace thermoform::sim
