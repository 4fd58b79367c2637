#include "analytic_targets.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace thermoform::sim::testing {

namespace {

SurfaceSample bed_sample(const Eigen::Vector3d& p, double height_mm)
{
  SurfaceSample s;
  s.signed_distance_mm = p.z() - height_mm;
  s.closest_point_mm = Eigen::Vector3d(p.x(), p.y(), height_mm);
  s.normal = Eigen::Vector3d::UnitZ();
  s.mold_face = -1;
  return s;
}

}  // namespace

SurfaceSample PlaneTarget::nearest(const Eigen::Vector3d& p) const
{
  return bed_sample(p, height_mm_);
}

SurfaceSample SphereTarget::nearest(const Eigen::Vector3d& p) const
{
  SurfaceSample s;
  Eigen::Vector3d offset = p - centre_mm_;
  const double r = offset.norm();
  s.normal = r > 0.0 ? Eigen::Vector3d(offset / r) : Eigen::Vector3d::UnitZ();
  s.signed_distance_mm = r - radius_mm_;
  s.closest_point_mm = centre_mm_ + radius_mm_ * s.normal;
  s.mold_face = 0;
  if (with_bed_) {
    const SurfaceSample bed = bed_sample(p, 0.0);
    if (bed.signed_distance_mm < s.signed_distance_mm) {
      return bed;
    }
  }
  return s;
}

SurfaceSample TruncatedConeTarget::nearest(const Eigen::Vector3d& p) const
{
  const double rho = std::hypot(p.x(), p.y());
  const Eigen::Vector2d q(rho, p.z());
  // The cross-section polygon, counter-clockwise in (rho, z).
  const Eigen::Vector2d poly[4] = {
      {0.0, 0.0}, {bottom_radius_mm_, 0.0}, {top_radius_mm_, height_mm_}, {0.0, height_mm_}};
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector2d closest = poly[0];
  bool inside = true;
  // Edge 3 -> 0 lies on the axis: it is not part of the surface.
  for (int e = 0; e < 3; ++e) {
    const Eigen::Vector2d a = poly[e];
    const Eigen::Vector2d b = poly[e + 1];
    const Eigen::Vector2d ab = b - a;
    const double t = std::clamp((q - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    const Eigen::Vector2d c = a + t * ab;
    const double d = (q - c).norm();
    if (d < best) {
      best = d;
      closest = c;
    }
    const double cross = ab.x() * (q - a).y() - ab.y() * (q - a).x();
    inside = inside && cross > 0.0;
  }
  inside = inside && q.y() < height_mm_;
  SurfaceSample s;
  s.signed_distance_mm = inside ? -best : best;
  const Eigen::Vector2d dir =
      rho > 0.0 ? Eigen::Vector2d(p.x() / rho, p.y() / rho) : Eigen::Vector2d(1.0, 0.0);
  s.closest_point_mm = Eigen::Vector3d(closest.x() * dir.x(), closest.x() * dir.y(), closest.y());
  Eigen::Vector3d normal = p - s.closest_point_mm;
  if (normal.norm() > 1e-12) {
    s.normal = (inside ? -1.0 : 1.0) * normal.normalized();
  } else {
    s.normal = Eigen::Vector3d::UnitZ();
  }
  s.mold_face = 0;
  const SurfaceSample bed = bed_sample(p, 0.0);
  if (bed.signed_distance_mm < s.signed_distance_mm) {
    return bed;
  }
  return s;
}

}  // namespace thermoform::sim::testing
