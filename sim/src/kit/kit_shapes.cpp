// The kit's simple solids, built directly (no boolean): extrusions, prisms and slots.
#include <cmath>
#include <map>
#include <numbers>
#include <utility>

#include "kit/kit_solids.hpp"

namespace thermoform::sim {

Solid extrude(const PlanarRegion& region, double z0, double z1)
{
  const auto n = region.vertices.rows();
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index t = 0; t < region.triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      ++directed[{region.triangles(t, k), region.triangles(t, (k + 1) % 3)}];
    }
  }
  std::vector<std::pair<int, int>> boundary;
  for (const auto& [edge, count] : directed) {
    if (directed.find({edge.second, edge.first}) == directed.end()) {
      boundary.push_back(edge);
    }
  }
  Solid solid;
  solid.vertices.resize(2 * n, 3);
  for (Eigen::Index v = 0; v < n; ++v) {
    solid.vertices.row(v) << region.vertices(v, 0), region.vertices(v, 1), z0;
    solid.vertices.row(n + v) << region.vertices(v, 0), region.vertices(v, 1), z1;
  }
  const auto nt = region.triangles.rows();
  solid.faces.resize(2 * nt + 2 * static_cast<Eigen::Index>(boundary.size()), 3);
  const int top = static_cast<int>(n);
  for (Eigen::Index t = 0; t < nt; ++t) {
    const int a = region.triangles(t, 0), b = region.triangles(t, 1), c = region.triangles(t, 2);
    solid.faces.row(t) << top + a, top + b, top + c;
    solid.faces.row(nt + t) << a, c, b;
  }
  Eigen::Index row = 2 * nt;
  // The region lies left of a boundary edge a -> b, so the wall faces to its right, outward.
  for (const auto& [a, b] : boundary) {
    solid.faces.row(row++) << a, b, top + b;
    solid.faces.row(row++) << a, top + b, top + a;
  }
  return solid;
}

Solid vertical_cylinder(const Eigen::Vector2d& centre, double radius, double z0, double z1,
                        bool circumscribed, int segments)
{
  const double corner = circumscribed ? radius / std::cos(std::numbers::pi / segments) : radius;
  PlanarRegion disc;
  disc.vertices.resize(segments + 1, 2);
  disc.triangles.resize(segments, 3);
  disc.vertices.row(segments) = centre.transpose();
  for (int i = 0; i < segments; ++i) {
    // Turned by a fraction of a segment so its corners do not line up with the other parts' edges.
    const double t = 0.23 + 2.0 * std::numbers::pi * i / segments;
    disc.vertices.row(i) << centre.x() + corner * std::cos(t), centre.y() + corner * std::sin(t);
    disc.triangles.row(i) << segments, i, (i + 1) % segments;
  }
  return extrude(disc, z0, z1);
}

Solid horizontal_slot(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double width, double z0, double z1)
{
  const Eigen::Vector2d along = (b - a).normalized();
  const Eigen::Vector2d side(-along.y() * width / 2.0, along.x() * width / 2.0);
  PlanarRegion box;
  box.vertices.resize(4, 2);
  box.vertices.row(0) = (a - side).transpose();
  box.vertices.row(1) = (b - side).transpose();
  box.vertices.row(2) = (b + side).transpose();
  box.vertices.row(3) = (a + side).transpose();
  box.triangles.resize(2, 3);
  box.triangles << 0, 1, 2, 0, 2, 3;
  return extrude(box, z0, z1);
}

}  // namespace thermoform::sim
