#include "mesh/sheet_mesher.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "thermoform/sim/errors.hpp"

namespace thermoform::sim {

SheetMesh make_sheet_mesh(double width_x_mm, double width_y_mm, double max_triangle_area_mm2)
{
  if (!(std::isfinite(width_x_mm) && width_x_mm > 0.0 && std::isfinite(width_y_mm) && width_y_mm > 0.0)) {
    throw InputError("sheet mesh: working area must be positive and finite");
  }
  if (!(std::isfinite(max_triangle_area_mm2) && max_triangle_area_mm2 > 0.0)) {
    throw InputError("--max-triangle-area: must be a positive number of mm^2");
  }
  // A cell of a x b holds two triangles of area a b / 2; keep cells as square
  // as the rectangle allows so the angles stay near 45 deg.
  const double cell = std::sqrt(2.0 * max_triangle_area_mm2);
  const int nx = std::max(1, static_cast<int>(std::ceil(width_x_mm / cell - 1e-9)));
  const int ny = std::max(1, static_cast<int>(std::ceil(width_y_mm / cell - 1e-9)));
  if (2.0 * nx * ny > 4.0e6) {
    throw InputError("--max-triangle-area: " + std::to_string(max_triangle_area_mm2) +
                     " mm^2 gives more than 4 million triangles");
  }
  const double sx = width_x_mm / nx;
  const double sy = width_y_mm / ny;
  SheetMesh mesh;
  mesh.rest_mm.resize((nx + 1) * (ny + 1), 2);
  mesh.clamped.assign(static_cast<std::size_t>((nx + 1) * (ny + 1)), 0);
  const auto index = [nx](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      mesh.rest_mm.row(index(i, j)) << -0.5 * width_x_mm + i * sx, -0.5 * width_y_mm + j * sy;
      mesh.clamped[static_cast<std::size_t>(index(i, j))] = (i == 0 || j == 0 || i == nx || j == ny) ? 1 : 0;
    }
  }
  // Exact coordinates on the symmetry axes keep mirrored vertices exactly mirrored.
  for (int k = 0; k < mesh.rest_mm.rows(); ++k) {
    for (int c = 0; c < 2; ++c) {
      if (std::abs(mesh.rest_mm(k, c)) < 1e-12) {
        mesh.rest_mm(k, c) = 0.0;
      }
    }
  }
  mesh.triangles.resize(2 * nx * ny, 3);
  int t = 0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int a = index(i, j);
      const int b = index(i + 1, j);
      const int c = index(i + 1, j + 1);
      const int d = index(i, j + 1);
      if ((i + j) % 2 == 0) {
        mesh.triangles.row(t++) << a, b, c;
        mesh.triangles.row(t++) << a, c, d;
      } else {
        mesh.triangles.row(t++) << a, b, d;
        mesh.triangles.row(t++) << b, c, d;
      }
    }
  }
  return mesh;
}

MeshQuality mesh_quality(const SheetMesh& mesh)
{
  MeshQuality q;
  q.min_angle_deg = 180.0;
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    Eigen::Vector2d p[3];
    for (int c = 0; c < 3; ++c) {
      p[c] = mesh.rest_mm.row(mesh.triangles(t, c)).transpose();
    }
    const Eigen::Vector2d e1 = p[1] - p[0];
    const Eigen::Vector2d e2 = p[2] - p[0];
    q.max_area_mm2 = std::max(q.max_area_mm2, 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x()));
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector2d u = p[(c + 1) % 3] - p[c];
      const Eigen::Vector2d v = p[(c + 2) % 3] - p[c];
      const double angle = std::acos(std::clamp(u.dot(v) / (u.norm() * v.norm()), -1.0, 1.0));
      q.min_angle_deg = std::min(q.min_angle_deg, angle * 180.0 / std::numbers::pi);
    }
  }
  return q;
}

}  // namespace thermoform::sim
