// The only translation unit that includes CGAL's AABB tree: exact closest points on the mold's
// triangles. Inside/outside comes from angle-weighted pseudo-normals (Baerentzen & Aanaes 2005),
// which is exact for a closed, consistently oriented manifold and costs nothing beyond the
// closest-point query.

#include "distance/mold_distance.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <thread>
#include <unordered_map>

#include "distance/closest_on_triangle.hpp"

namespace thermoform::sim {
namespace {

using detail::closest_on_triangle;
using detail::ClosestOnTriangle;
using detail::Feature;
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using TriangleIterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleIterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

Eigen::Vector3d to_eigen(const Point& p)
{
  return Eigen::Vector3d(p.x(), p.y(), p.z());
}

std::uint64_t edge_key(int a, int b)
{
  const auto lo = static_cast<std::uint32_t>(std::min(a, b));
  const auto hi = static_cast<std::uint32_t>(std::max(a, b));
  return (static_cast<std::uint64_t>(lo) << 32) | hi;
}

}  // namespace

struct MoldDistance::Impl {
  Positions3 vertices;
  Triangles faces;
  // One CGAL triangle per mold face, same index.
  std::vector<Triangle> pieces;
  Eigen::Vector3d low = Eigen::Vector3d::Zero();
  Eigen::Vector3d high = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> face_normal;
  std::vector<std::array<Eigen::Vector3d, 3>> edge_normal;  // per face, edge k = (corner k, corner k+1)
  std::vector<Eigen::Vector3d> vertex_normal;
  Tree tree;

  explicit Impl(const Mold& mold) : vertices(mold.vertices_mm), faces(mold.faces)
  {
    const auto face_count = static_cast<std::size_t>(faces.rows());
    pieces.reserve(face_count);
    if (vertices.rows() > 0) {
      low = vertices.colwise().minCoeff().transpose();
      high = vertices.colwise().maxCoeff().transpose();
    }
    face_normal.resize(face_count);
    edge_normal.resize(face_count);
    vertex_normal.assign(static_cast<std::size_t>(vertices.rows()), Eigen::Vector3d::Zero());
    std::unordered_map<std::uint64_t, Eigen::Vector3d> edge_sum;
    edge_sum.reserve(face_count * 2);
    for (Eigen::Index f = 0; f < faces.rows(); ++f) {
      std::array<Eigen::Vector3d, 3> p;
      for (int k = 0; k < 3; ++k) {
        p[static_cast<std::size_t>(k)] = vertices.row(faces(f, k)).transpose();
      }
      pieces.emplace_back(Point(p[0].x(), p[0].y(), p[0].z()), Point(p[1].x(), p[1].y(), p[1].z()),
                          Point(p[2].x(), p[2].y(), p[2].z()));
      Eigen::Vector3d n = (p[1] - p[0]).cross(p[2] - p[0]);
      const double length = n.norm();
      n = length > 0.0 ? Eigen::Vector3d(n / length) : Eigen::Vector3d::Zero();
      face_normal[static_cast<std::size_t>(f)] = n;
      for (int k = 0; k < 3; ++k) {
        const auto ku = static_cast<std::size_t>(k);
        const Eigen::Vector3d e1 = (p[(ku + 1) % 3] - p[ku]).normalized();
        const Eigen::Vector3d e2 = (p[(ku + 2) % 3] - p[ku]).normalized();
        const double angle = std::acos(std::clamp(e1.dot(e2), -1.0, 1.0));
        if (std::isfinite(angle)) {
          vertex_normal[static_cast<std::size_t>(faces(f, k))] += angle * n;
        }
        // Eigen vectors start uninitialised: insert an explicit zero.
        edge_sum.try_emplace(edge_key(faces(f, k), faces(f, (k + 1) % 3)), Eigen::Vector3d::Zero())
            .first->second += n;
      }
    }
    for (Eigen::Index f = 0; f < faces.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        edge_normal[static_cast<std::size_t>(f)][static_cast<std::size_t>(k)] =
            edge_sum.at(edge_key(faces(f, k), faces(f, (k + 1) % 3)));
      }
    }
    tree.insert(pieces.begin(), pieces.end());
    tree.build();
    // The first search sphere comes from the nearest of these hint points (a kd-tree). CGAL's default
    // takes each face's first corner, which repeats at every vertex shared by many faces and gives
    // kd-tree leaves of duplicates; the centroids are distinct. Built now, not lazily in a query.
    std::vector<Tree::Point_and_primitive_id> hints;
    hints.reserve(pieces.size());
    for (auto piece = pieces.cbegin(); piece != pieces.cend(); ++piece) {
      hints.emplace_back(CGAL::centroid(*piece), piece);
    }
    tree.accelerate_distance_queries(hints.begin(), hints.end());
    if (!pieces.empty()) {
      (void)tree.closest_point_and_primitive(Point(0.0, 0.0, 0.0));
    }
  }

  /// Distance from `query` to the mold's bounding box (0 inside it): a lower bound of the mold distance.
  double box_distance(const Eigen::Vector3d& query) const
  {
    return (low - query).cwiseMax(query - high).cwiseMax(0.0).norm();
  }

  SurfaceSample on_mold(const Eigen::Vector3d& query, int hint_face = -1) const
  {
    SurfaceSample sample;
    if (pieces.empty()) {
      sample.signed_distance_mm = std::numeric_limits<double>::infinity();
      return sample;
    }
    const Point point(query.x(), query.y(), query.z());
    std::size_t f = 0;
    if (hint_face >= 0 && hint_face < faces.rows()) {
      // A nearby surface point shrinks the first search sphere; the answer is the same without it.
      const auto piece = pieces.cbegin() + hint_face;
      const auto on_piece = closest_on_triangle(query, to_eigen(piece->vertex(0)), to_eigen(piece->vertex(1)),
                                                to_eigen(piece->vertex(2)));
      const Point hint_point(on_piece.point.x(), on_piece.point.y(), on_piece.point.z());
      const auto hit = tree.closest_point_and_primitive(point, std::make_pair(hint_point, piece));
      f = static_cast<std::size_t>(hit.second - pieces.cbegin());
    } else {
      const auto hit = tree.closest_point_and_primitive(point);
      f = static_cast<std::size_t>(hit.second - pieces.cbegin());
    }
    const auto fi = static_cast<Eigen::Index>(f);
    const Eigen::Vector3d a = vertices.row(faces(fi, 0)).transpose();
    const Eigen::Vector3d b = vertices.row(faces(fi, 1)).transpose();
    const Eigen::Vector3d c = vertices.row(faces(fi, 2)).transpose();
    const ClosestOnTriangle closest = closest_on_triangle(query, a, b, c);
    Eigen::Vector3d pseudo = Eigen::Vector3d::Zero();
    switch (closest.feature) {
      case Feature::vertex_a:
        pseudo = vertex_normal[static_cast<std::size_t>(faces(fi, 0))];
        break;
      case Feature::vertex_b:
        pseudo = vertex_normal[static_cast<std::size_t>(faces(fi, 1))];
        break;
      case Feature::vertex_c:
        pseudo = vertex_normal[static_cast<std::size_t>(faces(fi, 2))];
        break;
      case Feature::edge_ab:
        pseudo = edge_normal[f][0];
        break;
      case Feature::edge_bc:
        pseudo = edge_normal[f][1];
        break;
      case Feature::edge_ca:
        pseudo = edge_normal[f][2];
        break;
      case Feature::face:
        pseudo = face_normal[f];
        break;
    }
    const Eigen::Vector3d offset = query - closest.point;
    const double distance = offset.norm();
    const double side = offset.dot(pseudo) >= 0.0 ? 1.0 : -1.0;
    sample.signed_distance_mm = side * distance;
    sample.closest_point_mm = closest.point;
    // Far from the surface the gradient is the direction to the query point; on it, the pseudo-normal.
    const double pseudo_length = pseudo.norm();
    if (distance > 1e-9 * (1.0 + query.norm())) {
      sample.normal = side * offset / distance;
    } else if (pseudo_length > 0.0) {
      sample.normal = pseudo / pseudo_length;
    } else {
      sample.normal = Eigen::Vector3d::UnitZ();
    }
    sample.mold_face = static_cast<int>(f);
    return sample;
  }
};

MoldDistance::MoldDistance(const Mold& mold) : impl_(std::make_unique<Impl>(mold)) {}

MoldDistance::~MoldDistance() = default;

SurfaceSample MoldDistance::nearest_on_mold(const Eigen::Vector3d& point_mm) const
{
  return impl_->on_mold(point_mm);
}

SurfaceSample MoldDistance::nearest(const Eigen::Vector3d& point_mm) const
{
  return nearest_from(point_mm, -1);
}

SurfaceSample MoldDistance::nearest_from(const Eigen::Vector3d& point_mm, int hint_face) const
{
  // The target is the union of the mold and the half-space below the bed; outside both, the
  // distance to the union is the smaller of the two distances.
  const double bed_distance = point_mm.z();
  SurfaceSample bed;
  bed.signed_distance_mm = bed_distance;
  bed.closest_point_mm = Eigen::Vector3d(point_mm.x(), point_mm.y(), 0.0);
  bed.normal = Eigen::Vector3d::UnitZ();
  bed.mold_face = -1;
  // Beside the mold and low (most of a formed sheet), the bed is nearer than the mold's box.
  if (bed_distance < impl_->box_distance(point_mm)) {
    return bed;
  }
  SurfaceSample mold = impl_->on_mold(point_mm, hint_face);
  return bed_distance < mold.signed_distance_mm ? bed : mold;
}

void MoldDistance::nearest_all(const Positions3& points_mm, std::vector<SurfaceSample>& out) const
{
  const auto count = static_cast<std::size_t>(points_mm.rows());
  // Samples of the previous call for the same points make good hints: sheet vertices move little per step.
  const bool hinted = out.size() == count;
  out.resize(count);
  auto run = [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      out[i] = nearest_from(points_mm.row(static_cast<Eigen::Index>(i)).transpose(),
                            hinted ? out[i].mold_face : -1);
    }
  };
  const std::size_t hardware = std::max(1u, std::thread::hardware_concurrency());
  // Below a few hundred points a thread start costs more than the queries.
  const std::size_t workers = std::min(hardware, std::max<std::size_t>(1, count / 256));
  if (workers <= 1) {
    run(0, count);
    return;
  }
  std::vector<std::thread> threads;
  threads.reserve(workers - 1);
  const std::size_t chunk = (count + workers - 1) / workers;
  for (std::size_t w = 1; w < workers; ++w) {
    threads.emplace_back(run, std::min(count, w * chunk), std::min(count, (w + 1) * chunk));
  }
  run(0, std::min(count, chunk));
  for (auto& thread : threads) {
    thread.join();
  }
}

}  // namespace thermoform::sim
