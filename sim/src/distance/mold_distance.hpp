#pragma once
// The collision target the simulation queries: the mold (exact closest point on its
// triangles, CGAL AABB tree) plus the bed plane z = 0. CGAL stays inside mold_distance.cpp.

#include <memory>
#include <vector>

#include "thermoform/sim/geometry.hpp"

#include "distance/collision_target.hpp"

namespace thermoform::sim {

/// Signed distance, closest point and outward normal to the union of the mold and the half-space below the
/// bed. signed_distance_mm < 0 inside the mold or below the bed. The normal is the unit gradient of the
/// signed distance: (p - closest) / |p - closest| made to point outward, or the feature's (angle-weighted)
/// pseudo-normal when the point lies on the surface. Build once per mold; all queries are const and
/// thread-safe.
class MoldDistance final : public CollisionTarget {
 public:
  /// Builds the AABB tree over `mold` (closed, outward oriented, as load_mold()/place_mold() make it).
  explicit MoldDistance(const Mold& mold);
  ~MoldDistance() override;
  MoldDistance(const MoldDistance&) = delete;
  MoldDistance& operator=(const MoldDistance&) = delete;

  /// Nearest point of mold or bed to `point_mm` (machine frame, mm).
  [[nodiscard]] SurfaceSample nearest(const Eigen::Vector3d& point_mm) const override;

  /// As nearest(point_mm), starting the search from mold face `hint_face` (e.g. the previous step's
  /// answer for this point; -1 for none). Same result, faster when the hint is close.
  [[nodiscard]] SurfaceSample nearest_from(const Eigen::Vector3d& point_mm, int hint_face) const override;

  /// Nearest point for every row of `points_mm`, in parallel over the hardware threads; `out` is resized to
  /// points_mm.rows(). If `out` already holds one sample per point (the previous call for the same sheet),
  /// their faces serve as hints: keep the vector between steps.
  void nearest_all(const Positions3& points_mm, std::vector<SurfaceSample>& out) const;

  /// Nearest point on the mold alone (ignores the bed), for tests and the vent planner.
  [[nodiscard]] SurfaceSample nearest_on_mold(const Eigen::Vector3d& point_mm) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace thermoform::sim
