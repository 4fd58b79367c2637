#pragma once
// Collision targets with closed-form distances, for tests that must not
// depend on the mold loader.

#include "distance/collision_target.hpp"

namespace thermoform::sim::testing {

/// The bed alone: the half-space z < height_mm is inside.
class PlaneTarget : public CollisionTarget {
 public:
  explicit PlaneTarget(double height_mm = 0.0) : height_mm_(height_mm) {}
  [[nodiscard]] SurfaceSample nearest(const Eigen::Vector3d& p) const override;

 private:
  double height_mm_;
};

/// A solid ball, optionally united with the bed at z = 0.
class SphereTarget : public CollisionTarget {
 public:
  SphereTarget(const Eigen::Vector3d& centre_mm, double radius_mm, bool with_bed)
      : centre_mm_(centre_mm), radius_mm_(radius_mm), with_bed_(with_bed)
  {
  }
  [[nodiscard]] SurfaceSample nearest(const Eigen::Vector3d& p) const override;

 private:
  Eigen::Vector3d centre_mm_;
  double radius_mm_;
  bool with_bed_;
};

/// The paper's truncated cone (Sec. 7.1) standing on the bed at the origin,
/// united with the bed; exact distances through the (rho, z) half-plane.
class TruncatedConeTarget : public CollisionTarget {
 public:
  TruncatedConeTarget(double height_mm = 30.0, double top_radius_mm = 10.0, double bottom_radius_mm = 20.0)
      : height_mm_(height_mm), top_radius_mm_(top_radius_mm), bottom_radius_mm_(bottom_radius_mm)
  {
  }
  [[nodiscard]] SurfaceSample nearest(const Eigen::Vector3d& p) const override;

 private:
  double height_mm_;
  double top_radius_mm_;
  double bottom_radius_mm_;
};

}  // namespace thermoform::sim::testing
