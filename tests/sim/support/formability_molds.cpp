#include "support/formability_molds.hpp"

#include <Eigen/Core>
#include <cmath>
#include <numbers>

#include "mesh/mold_loader.hpp"

namespace thermoform::sim::testing {

Mold lathe(const std::vector<std::pair<double, double>>& profile, int segments, const MachineProfile& machine)
{
  const auto rings = static_cast<int>(profile.size());
  Positions3 v(2 + rings * segments, 3);
  v.row(0) = Eigen::RowVector3d(0.0, 0.0, profile.front().second);
  for (int k = 0; k < rings; ++k) {
    for (int j = 0; j < segments; ++j) {
      const double a = 2.0 * std::numbers::pi * j / segments;
      v.row(1 + k * segments + j) = Eigen::RowVector3d(profile[k].first * std::cos(a),
                                                       profile[k].first * std::sin(a), profile[k].second);
    }
  }
  const int top = 1 + rings * segments;
  v.row(top) = Eigen::RowVector3d(0.0, 0.0, profile.back().second);
  std::vector<Eigen::RowVector3i> faces;
  auto at = [&](int k, int j) { return 1 + k * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) {
    faces.emplace_back(0, at(0, j + 1), at(0, j));
    for (int k = 0; k + 1 < rings; ++k) {
      faces.emplace_back(at(k, j), at(k, j + 1), at(k + 1, j + 1));
      faces.emplace_back(at(k, j), at(k + 1, j + 1), at(k + 1, j));
    }
    faces.emplace_back(top, at(rings - 1, j), at(rings - 1, j + 1));
  }
  Triangles f(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t i = 0; i < faces.size(); ++i) {
    f.row(static_cast<Eigen::Index>(i)) = faces[i];
  }
  MoldLoadOptions options;
  options.check_machine_fit = false;
  return place_mold(std::move(v), std::move(f), options, machine, "lathe");
}

Mold two_posts(double slot, double post_height)
{
  const double a = 10.0 - slot / 2.0;
  const double b = 10.0 + slot / 2.0;
  const double top = 2.0 + post_height;
  const std::vector<std::pair<double, double>> loop = {{0, 0},  {a, 0},    {b, 0},   {20, 0},
                                                       {20, 2}, {20, top}, {b, top}, {b, 2},
                                                       {a, 2},  {a, top},  {0, top}, {0, 2}};
  const int n = static_cast<int>(loop.size());
  Positions3 v(2 * n, 3);
  for (int k = 0; k < n; ++k) {
    v.row(k) = Eigen::RowVector3d(loop[k].first, 0.0, loop[k].second);
    v.row(n + k) = Eigen::RowVector3d(loop[k].first, 8.0, loop[k].second);
  }
  std::vector<Eigen::RowVector3i> faces;
  for (int k = 0; k < n; ++k) {
    const int l = (k + 1) % n;
    faces.emplace_back(k, l, n + l);
    faces.emplace_back(k, n + l, n + k);
  }
  // The caps as rectangles over the loop's points: base left, middle, right; post left, right.
  const int rectangles[5][4] = {{0, 1, 8, 11}, {1, 2, 7, 8}, {2, 3, 4, 7}, {11, 8, 9, 10}, {7, 4, 5, 6}};
  for (const auto& r : rectangles) {
    faces.emplace_back(r[0], r[2], r[1]);
    faces.emplace_back(r[0], r[3], r[2]);
    faces.emplace_back(n + r[0], n + r[1], n + r[2]);
    faces.emplace_back(n + r[0], n + r[2], n + r[3]);
  }
  Triangles f(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t i = 0; i < faces.size(); ++i) {
    f.row(static_cast<Eigen::Index>(i)) = faces[i];
  }
  MachineProfile machine;
  machine.name = "paper-former";
  return place_mold(std::move(v), std::move(f), MoldLoadOptions{}, machine, "two-posts");
}

}  // namespace thermoform::sim::testing
