#pragma once
// The split of an elimination tree for a two-thread factorisation: rows in
// disjoint subtrees do not read each other's columns, so two balanced groups
// of subtrees can be factorised at the same time, then the rows above them.

#include <atomic>
#include <barrier>
#include <vector>

#include "parallel/parallel_for.hpp"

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

/// Runs `group(g, stop, computed)` for the two groups g = 0, 1 (the caller's
/// workspace g), at once when `two_threads` (group 1 on a second thread), one
/// after the other otherwise; a part that fails sets `stop` for the others.
/// Then, unless a group failed, `top(part, parts, stop, computed)` for the
/// top rows: with `two_threads` and `split_top`, parts 0 and 1 of 2 on the two
/// threads, once both groups are done (the top then shares its rows out and
/// keeps their order itself); otherwise part 0 of 1 on the calling thread. False as soon as one part fails;
/// `computed` gets the rows computed in all.
template <class Count, class Group, class Top>
bool factorize_split(bool two_threads, bool split_top, Count& computed, Group&& group, Top&& top)
{
  std::atomic<bool> stop{false};
  Count counts[2] = {0, 0};
  bool positive[2] = {false, false};
  bool top_positive[2] = {true, true};
  const auto run = [&](int g) {
    positive[g] = group(g, &stop, counts[g]);
    if (!positive[g]) {
      stop.store(true, std::memory_order_relaxed);
    }
  };
  const auto run_top = [&](int part, int parts) {
    top_positive[part] = top(part, parts, &stop, counts[part]);
    if (!top_positive[part]) {
      stop.store(true, std::memory_order_relaxed);
    }
  };
  if (two_threads && split_top) {
    std::barrier groups_done(2);
    run_pieces(2, [&](int part) {
      run(part);
      groups_done.arrive_and_wait();
      if (positive[0] && positive[1]) {
        run_top(part, 2);
      }
    });
  } else {
    run_two_parts(two_threads, run);
    if (positive[0] && positive[1]) {
      run_top(0, 1);
    }
  }
  computed = counts[0] + counts[1];
  return positive[0] && positive[1] && top_positive[0] && top_positive[1];
}

}  // namespace thermoform::sim
