#include "solver/positive_ldlt.hpp"

#include <algorithm>
#include <atomic>
#include <thread>

namespace thermoform::sim {

void PositiveLdlt::analyze(const Matrix& a, int threads, double parallel_min_work)
{
  analyzePattern(a);
  for (auto& rows : group_rows_) {
    rows.clear();
  }
  top_rows_.clear();
  const Eigen::Index n = a.rows();
  for (Workspace& ws : workspace_) {
    ws.y.assign(static_cast<std::size_t>(n), 0.0);
    ws.pattern.resize(static_cast<std::size_t>(n));
    ws.tags.resize(static_cast<std::size_t>(n));
  }
  if (threads < 2 || n == 0) {
    return;
  }
  // Work of column i is about count_i^2 flops; a subtree's work is the sum
  // below its root. A parent's index is larger than its children's.
  std::vector<double> subtree(static_cast<std::size_t>(n), 0.0);
  std::vector<std::vector<StorageIndex>> children(static_cast<std::size_t>(n));
  std::vector<StorageIndex> open;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double count = m_nonZerosPerCol[i];
    subtree[static_cast<std::size_t>(i)] += count * count;
    const StorageIndex parent = m_parent[i];
    if (parent >= 0) {
      subtree[static_cast<std::size_t>(parent)] += subtree[static_cast<std::size_t>(i)];
      children[static_cast<std::size_t>(parent)].push_back(static_cast<StorageIndex>(i));
    } else {
      open.push_back(static_cast<StorageIndex>(i));
    }
  }
  double total = 0.0;
  for (StorageIndex root : open) {
    total += subtree[static_cast<std::size_t>(root)];
  }
  if (total < parallel_min_work) {
    return;
  }
  // Move the heaviest subtree's root to the top while that subtree outweighs
  // all the others together: then the subtrees can be dealt into two groups.
  std::vector<char> group(static_cast<std::size_t>(n), -1);  // -1: top
  const auto heavier = [&](StorageIndex l, StorageIndex r) {
    return subtree[static_cast<std::size_t>(l)] > subtree[static_cast<std::size_t>(r)];
  };
  double top_work = 0.0;
  for (;;) {
    std::sort(open.begin(), open.end(), heavier);
    double rest = 0.0;
    for (std::size_t k = 1; k < open.size(); ++k) {
      rest += subtree[static_cast<std::size_t>(open[k])];
    }
    const StorageIndex heaviest = open.front();
    if (subtree[static_cast<std::size_t>(heaviest)] <= rest ||
        children[static_cast<std::size_t>(heaviest)].empty()) {
      break;
    }
    open.erase(open.begin());
    const double count = m_nonZerosPerCol[heaviest];
    top_work += count * count;
    open.insert(open.end(), children[static_cast<std::size_t>(heaviest)].begin(),
                children[static_cast<std::size_t>(heaviest)].end());
  }
  double group_work[2] = {0.0, 0.0};
  for (StorageIndex root : open) {  // heaviest first, into the lighter group
    const int g = group_work[0] <= group_work[1] ? 0 : 1;
    group_work[g] += subtree[static_cast<std::size_t>(root)];
    group[static_cast<std::size_t>(root)] = static_cast<char>(g);
  }
  if (total / (std::max(group_work[0], group_work[1]) + top_work) < 1.2) {
    return;  // not worth a thread
  }
  for (Eigen::Index i = n - 1; i >= 0; --i) {
    const StorageIndex parent = m_parent[i];
    if (group[static_cast<std::size_t>(i)] < 0 && parent >= 0) {
      group[static_cast<std::size_t>(i)] = group[static_cast<std::size_t>(parent)];
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const char g = group[static_cast<std::size_t>(i)];
    (g < 0 ? top_rows_ : group_rows_[static_cast<std::size_t>(g)]).push_back(static_cast<StorageIndex>(i));
  }
}

bool PositiveLdlt::factorize_rows(const CholMatrixType& permuted, const std::vector<StorageIndex>* rows,
                                  Workspace& ws, const std::atomic<bool>* stop, Eigen::Index& computed)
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
    std::atomic<bool> stop{false};
    Eigen::Index computed[2] = {0, 0};
    bool group_positive[2] = {false, false};
    std::thread second([&] {
      group_positive[1] = factorize_rows(permuted, &group_rows_[1], workspace_[1], &stop, computed[1]);
      if (!group_positive[1]) {
        stop.store(true, std::memory_order_relaxed);
      }
    });
    group_positive[0] = factorize_rows(permuted, &group_rows_[0], workspace_[0], &stop, computed[0]);
    if (!group_positive[0]) {
      stop.store(true, std::memory_order_relaxed);
    }
    second.join();
    positive = group_positive[0] && group_positive[1] &&
               factorize_rows(permuted, &top_rows_, workspace_[0], nullptr, computed[0]);
    pivots_computed_ = computed[0] + computed[1];
  }
  m_info = positive ? Eigen::Success : Eigen::NumericalIssue;
  m_factorizationIsOk = positive;
  return positive;
}

}  // namespace thermoform::sim
