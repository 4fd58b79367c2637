#include "solver/tree_split.hpp"

#include <algorithm>
#include <cstddef>

namespace thermoform::sim {

TreeSplit split_elimination_tree(const int* parent, const std::vector<double>& work, double min_work)
{
  TreeSplit split;
  const auto n = static_cast<int>(work.size());
  // A subtree's work is the sum below its root; a parent's index is larger than its children's.
  std::vector<double> subtree(work);
  std::vector<std::vector<int>> children(static_cast<std::size_t>(n));
  std::vector<int> open;
  for (int i = 0; i < n; ++i) {
    if (parent[i] >= 0) {
      subtree[static_cast<std::size_t>(parent[i])] += subtree[static_cast<std::size_t>(i)];
      children[static_cast<std::size_t>(parent[i])].push_back(i);
    } else {
      open.push_back(i);
    }
  }
  double total = 0.0;
  for (int root : open) {
    total += subtree[static_cast<std::size_t>(root)];
  }
  if (n == 0 || total < min_work) {
    return split;
  }
  // Move the heaviest subtree's root to the top while that subtree outweighs
  // all the others together: then the subtrees can be dealt into two groups.
  std::vector<char> group(static_cast<std::size_t>(n), -1);  // -1: top
  const auto heavier = [&](int l, int r) {
    return subtree[static_cast<std::size_t>(l)] > subtree[static_cast<std::size_t>(r)];
  };
  double top_work = 0.0;
  for (;;) {
    std::sort(open.begin(), open.end(), heavier);
    double rest = 0.0;
    for (std::size_t k = 1; k < open.size(); ++k) {
      rest += subtree[static_cast<std::size_t>(open[k])];
    }
    const int heaviest = open.front();
    if (subtree[static_cast<std::size_t>(heaviest)] <= rest ||
        children[static_cast<std::size_t>(heaviest)].empty()) {
      break;
    }
    open.erase(open.begin());
    top_work += work[static_cast<std::size_t>(heaviest)];
    open.insert(open.end(), children[static_cast<std::size_t>(heaviest)].begin(),
                children[static_cast<std::size_t>(heaviest)].end());
  }
  double group_work[2] = {0.0, 0.0};
  for (int root : open) {  // heaviest first, into the lighter group
    const int g = group_work[0] <= group_work[1] ? 0 : 1;
    group_work[g] += subtree[static_cast<std::size_t>(root)];
    group[static_cast<std::size_t>(root)] = static_cast<char>(g);
  }
  if (total / (std::max(group_work[0], group_work[1]) + top_work) < 1.2) {
    return split;  // not worth a thread
  }
  for (int i = n - 1; i >= 0; --i) {
    if (group[static_cast<std::size_t>(i)] < 0 && parent[i] >= 0) {
      group[static_cast<std::size_t>(i)] = group[static_cast<std::size_t>(parent[i])];
    }
  }
  for (int i = 0; i < n; ++i) {
    const char g = group[static_cast<std::size_t>(i)];
    (g < 0 ? split.top_rows : split.group_rows[static_cast<std::size_t>(g)]).push_back(i);
  }
  return split;
}

}  // namespace thermoform::sim
