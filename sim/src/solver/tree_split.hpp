#pragma once
// The split of an elimination tree for a two-thread factorisation: rows in
// disjoint subtrees do not read each other's columns, so two balanced groups
// of subtrees can be factorised at the same time, then the rows above them.

#include <cstdint>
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

}  // namespace thermoform::sim
