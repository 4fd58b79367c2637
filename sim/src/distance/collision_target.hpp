#pragma once
// The seam between the simulation and the mold's distance structure: the
// physics asks for the nearest surface point and never sees CGAL or a file.

#include <Eigen/Core>

namespace thermoform::sim {

/// The nearest point of the collision target (mold plus bed plane) to a query point.
struct SurfaceSample {
  double signed_distance_mm = 0.0;  ///< > 0 outside the mold and above the bed, < 0 inside
  Eigen::Vector3d closest_point_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit gradient of the signed distance
  int mold_face = -1;  ///< nearest mold triangle, -1 when the bed plane is nearest
};

/// Distance queries against the mold and the bed. Implementations are
/// thread-safe for concurrent const queries.
class CollisionTarget {
 public:
  virtual ~CollisionTarget() = default;
  /// Nearest surface point to `point_mm` (machine frame, mm).
  [[nodiscard]] virtual SurfaceSample nearest(const Eigen::Vector3d& point_mm) const = 0;
  /// As nearest(), with a hint: `hint_face` is a mold face near the answer (e.g. the mold_face of this
  /// point's previous sample; -1 for none). Same result; an implementation may use it to answer faster.
  [[nodiscard]] virtual SurfaceSample nearest_from(const Eigen::Vector3d& point_mm, int hint_face) const
  {
    (void)hint_face;
    return nearest(point_mm);
  }
};

}  // namespace thermoform::sim
