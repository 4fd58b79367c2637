#include "mesh/canonical_order.hpp"

#include <algorithm>
#include <array>
#include <numeric>
#include <tuple>
#include <vector>

namespace thermoform::sim {

void put_in_canonical_order(Positions3& vertices, Triangles& faces)
{
  const auto count = static_cast<int>(vertices.rows());
  std::vector<int> order(static_cast<std::size_t>(count));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return std::tie(vertices(a, 0), vertices(a, 1), vertices(a, 2)) <
           std::tie(vertices(b, 0), vertices(b, 1), vertices(b, 2));
  });
  std::vector<int> renumbered(static_cast<std::size_t>(count));
  Positions3 sorted(count, 3);
  for (int k = 0; k < count; ++k) {
    renumbered[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])] = k;
    sorted.row(k) = vertices.row(order[static_cast<std::size_t>(k)]);
  }
  std::vector<std::array<int, 3>> rows(static_cast<std::size_t>(faces.rows()));
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    std::array<int, 3> face{renumbered[static_cast<std::size_t>(faces(f, 0))],
                            renumbered[static_cast<std::size_t>(faces(f, 1))],
                            renumbered[static_cast<std::size_t>(faces(f, 2))]};
    std::rotate(face.begin(), std::min_element(face.begin(), face.end()), face.end());
    rows[static_cast<std::size_t>(f)] = face;
  }
  std::sort(rows.begin(), rows.end());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      faces(f, c) = rows[static_cast<std::size_t>(f)][static_cast<std::size_t>(c)];
    }
  }
  vertices = std::move(sorted);
}

}  // namespace thermoform::sim
