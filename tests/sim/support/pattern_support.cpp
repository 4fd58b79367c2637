#include "pattern_support.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <numbers>

namespace thermoform::sim::testing {

SheetMesh grid_sheet(double side_mm, int cells)
{
  SheetMesh sheet;
  const int n = cells + 1;
  sheet.rest_mm.resize(n * n, 2);
  sheet.clamped.assign(n * n, 0);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int v = j * n + i;
      sheet.rest_mm(v, 0) = -side_mm / 2 + side_mm * i / cells;
      sheet.rest_mm(v, 1) = -side_mm / 2 + side_mm * j / cells;
      sheet.clamped[v] = (i == 0 || j == 0 || i == cells || j == cells) ? 1 : 0;
    }
  }
  sheet.triangles.resize(2 * cells * cells, 3);
  int t = 0;
  for (int j = 0; j < cells; ++j) {
    for (int i = 0; i < cells; ++i) {
      const int a = j * n + i;
      sheet.triangles.row(t++) << a, a + 1, a + n + 1;
      sheet.triangles.row(t++) << a, a + n + 1, a + n;
    }
  }
  return sheet;
}

FormedSheet scripted_forming(const SheetMesh& sheet, const std::function<double(double, double)>& depth_mm,
                             double depth_per_step_mm, StepObserver& observer)
{
  const auto n = sheet.rest_mm.rows();
  std::vector<int> attach_at(n, -1);
  std::vector<double> depth(n, 0.0);
  int last_step = 1;
  for (Eigen::Index v = 0; v < n; ++v) {
    if (sheet.clamped[v] != 0) {
      continue;
    }
    depth[v] = depth_mm(sheet.rest_mm(v, 0), sheet.rest_mm(v, 1));
    attach_at[v] = 1 + static_cast<int>(std::floor(depth[v] / depth_per_step_mm));
    last_step = std::max(last_step, attach_at[v]);
  }
  Positions3 positions(n, 3);
  positions.leftCols<2>() = sheet.rest_mm;
  positions.col(2).setZero();
  std::vector<int> attached(n, -1);
  {
    const StepState loading{Stage::loading, 0, 0.0, positions, attached, {}};
    observer.on_step(loading);
  }
  for (int step = 1; step <= last_step; ++step) {
    std::vector<int> newly;
    for (Eigen::Index v = 0; v < n; ++v) {
      if (attach_at[v] == step) {
        attached[v] = step;
        positions(v, 2) = -depth[v];
        newly.push_back(static_cast<int>(v));
      } else if (attached[v] < 0 && sheet.clamped[v] == 0) {
        positions(v, 2) = -(step - 1) * depth_per_step_mm;  // the free sheet sinks with the front
      }
    }
    const StepState state{Stage::vacuum, step, 80000.0, positions, attached, newly};
    observer.on_step(state);
  }
  FormedSheet formed;
  formed.sheet = sheet;
  formed.positions_mm = positions;
  formed.attached_step = attached;
  formed.area_ratio = Eigen::VectorXd::Ones(sheet.triangles.rows());
  formed.thickness_mm = Eigen::VectorXd::Ones(sheet.triangles.rows());
  return formed;
}

namespace {

// Ericson, Real-Time Collision Detection, 5.1.5.
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c)
{
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0)
    return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3)
    return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0)
    return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6)
    return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0)
    return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace

Eigen::Vector3d barycentric(const Eigen::Vector2d& q, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                            const Eigen::Vector2d& c)
{
  auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return u.x() * v.y() - u.y() * v.x();
  };
  const double area = cross(b - a, c - a);
  Eigen::Vector3d w;
  w.x() = cross(c - b, q - b) / area;
  w.y() = cross(a - c, q - c) / area;
  w.z() = 1.0 - w.x() - w.y();
  return w;
}

BruteForceMold::BruteForceMold(Positions3 vertices_mm, Triangles faces, bool with_bed)
    : vertices_(std::move(vertices_mm)), faces_(std::move(faces)), with_bed_(with_bed)
{
}

SurfaceSample BruteForceMold::nearest(const Eigen::Vector3d& point_mm) const
{
  SurfaceSample best;
  double best_d2 = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_normal = Eigen::Vector3d::UnitZ();
  for (Eigen::Index f = 0; f < faces_.rows(); ++f) {
    const Eigen::Vector3d a = vertices_.row(faces_(f, 0)).transpose();
    const Eigen::Vector3d b = vertices_.row(faces_(f, 1)).transpose();
    const Eigen::Vector3d c = vertices_.row(faces_(f, 2)).transpose();
    const Eigen::Vector3d q = closest_on_triangle(point_mm, a, b, c);
    const double d2 = (q - point_mm).squaredNorm();
    if (d2 < best_d2 - 1e-12) {
      best_d2 = d2;
      best.closest_point_mm = q;
      best.mold_face = static_cast<int>(f);
      best_normal = (b - a).cross(c - a).normalized();
    }
  }
  const double d = std::sqrt(best_d2);
  const bool inside = best.mold_face >= 0 && (point_mm - best.closest_point_mm).dot(best_normal) < 0;
  best.signed_distance_mm = inside ? -d : d;
  best.normal =
      d > 1e-9 ? Eigen::Vector3d((point_mm - best.closest_point_mm) / best.signed_distance_mm) : best_normal;
  if (with_bed_ && !inside && point_mm.z() < d) {
    best.signed_distance_mm = point_mm.z();
    best.closest_point_mm = Eigen::Vector3d(point_mm.x(), point_mm.y(), 0.0);
    best.normal = Eigen::Vector3d::UnitZ();
    best.mold_face = -1;
  }
  return best;
}

Mold box_mold(double x0, double x1, double y0, double y1, double height_mm)
{
  Mold mold;
  mold.vertices_mm.resize(8, 3);
  for (int i = 0; i < 8; ++i) {
    mold.vertices_mm.row(i) << ((i & 1) ? x1 : x0), ((i & 2) ? y1 : y0), ((i & 4) ? height_mm : 0.0);
  }
  mold.faces.resize(12, 3);
  mold.faces << 0, 2, 1, 1, 2, 3,  // bottom (normal -z)
      4, 5, 6, 5, 7, 6,            // top
      0, 1, 5, 0, 5, 4,            // y0
      2, 6, 7, 2, 7, 3,            // y1
      0, 4, 6, 0, 6, 2,            // x0
      1, 3, 7, 1, 7, 5;            // x1
  return mold;
}

Mold truncated_cone_mold(double bottom_radius_mm, double top_radius_mm, double height_mm, int segments)
{
  Mold mold;
  const int n = segments;
  mold.vertices_mm.resize(2 * n + 2, 3);
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * std::numbers::pi * i / n;
    mold.vertices_mm.row(i) << bottom_radius_mm * std::cos(a), bottom_radius_mm * std::sin(a), 0.0;
    mold.vertices_mm.row(n + i) << top_radius_mm * std::cos(a), top_radius_mm * std::sin(a), height_mm;
  }
  mold.vertices_mm.row(2 * n) << 0, 0, 0;
  mold.vertices_mm.row(2 * n + 1) << 0, 0, height_mm;
  mold.faces.resize(4 * n, 3);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    mold.faces.row(4 * i) << i, j, n + j;
    mold.faces.row(4 * i + 1) << i, n + j, n + i;
    mold.faces.row(4 * i + 2) << n + i, n + j, 2 * n + 1;
    mold.faces.row(4 * i + 3) << j, i, 2 * n;
  }
  mold.corner_uv.resize(3 * mold.faces.rows(), 2);
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const auto v = mold.faces(f, k);
      mold.corner_uv(3 * f + k, 0) = (mold.vertices_mm(v, 0) + bottom_radius_mm) / (2 * bottom_radius_mm);
      mold.corner_uv(3 * f + k, 1) = (mold.vertices_mm(v, 1) + bottom_radius_mm) / (2 * bottom_radius_mm);
    }
  }
  return mold;
}

}  // namespace thermoform::sim::testing
