#pragma once
// The split of an elimination tree for a two-thread factorisation: rows in
// disjoint subtrees do not read each other's columns, so two balanced groups
// of subtrees can be factorised at the same time, then the rows above them.

#include <atomic>
#include <thread>
#include <vector>

namespace thermoform::sim {

struct TreeSplit {
  std::vector<int> group_rows[2];  ///< rows of the two subtree groups, increasing (both empty: serial)
  std::vector<int> top_rows;       ///< rows above both groups, increasing
  [[nodiscard]] bool parallel() const { return !top_rows.empty() || !group_rows[1].empty(); }
};

/// `parent[i]` (> i, or -1 for a root) and `work[i]` (the flops of row i,
/// about) of an elimination tree. Serial (empty groups) when the total work is
/// below `min_work` or two threads would not gain a fifth.
TreeSplit split_elimination_tree(const int* parent, const std::vector<double>& work, double min_work);

/// Runs `factorize_rows(rows, workspace, stop, computed)` on the two groups at
/// once (workspaces 1 and 0), then on the top rows (workspace 0). A group that
/// fails sets `stop` for the other; false as soon as one part fails. `computed`
/// gets the rows computed in all.
template <class Count, class FactorizeRows>
bool factorize_on_two_threads(const TreeSplit& split, Count& computed, FactorizeRows&& factorize_rows)
{
  std::atomic<bool> stop{false};
  Count counts[2] = {0, 0};
  bool positive[2] = {false, false};
  std::thread second([&] {
    positive[1] = factorize_rows(split.group_rows[1], 1, &stop, counts[1]);
    if (!positive[1]) {
      stop.store(true, std::memory_order_relaxed);
    }
  });
  positive[0] = factorize_rows(split.group_rows[0], 0, &stop, counts[0]);
  if (!positive[0]) {
    stop.store(true, std::memory_order_relaxed);
  }
  second.join();
  const bool all = positive[0] && positive[1] && factorize_rows(split.top_rows, 0, nullptr, counts[0]);
  computed = counts[0] + counts[1];
  return all;
}

}  // namespace thermoform::sim
