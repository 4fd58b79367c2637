#pragma once
// Per-vertex nearest-surface samples with a conservative skip: the signed
// distance is 1-Lipschitz, so a vertex that moved less than its last distance
// minus a radius cannot be within that radius and needs no new query.

#include <vector>

#include "thermoform/sim/geometry.hpp"

#include "distance/collision_target.hpp"

namespace thermoform::sim {

class DistanceCache {
 public:
  /// Queries go to `target` (kept by reference), from `threads` threads.
  DistanceCache(const CollisionTarget& target, int vertex_count, int threads);

  /// Makes the sample exact at `x` for every vertex with mask[v] != 0 whose
  /// distance may be below `radius_mm`. Returns the number of queries made.
  int update(const Positions3& x, const std::vector<char>& mask, double radius_mm);
  /// Queries vertex `v` at `point_mm` now.
  const SurfaceSample& refresh(int v, const Eigen::Vector3d& point_mm);

  /// The last sample of `v` and where it was taken.
  [[nodiscard]] const SurfaceSample& sample(int v) const { return samples_[v]; }
  /// True when the last sample of `v` was taken exactly at `point_mm`.
  [[nodiscard]] bool exact_at(int v, const Eigen::Vector3d& point_mm) const
  {
    return valid_[v] != 0 && query_mm_[v] == point_mm;
  }
  /// A lower bound of the signed distance of `v` at `point_mm` (mm).
  [[nodiscard]] double distance_lower_bound(int v, const Eigen::Vector3d& point_mm) const;
  /// A lower bound of the unsigned distance of `v` at `point_mm` (mm, >= 0).
  [[nodiscard]] double unsigned_lower_bound(int v, const Eigen::Vector3d& point_mm) const;

  [[nodiscard]] const CollisionTarget& target() const { return target_; }
  [[nodiscard]] long long query_count() const { return query_count_; }

 private:
  const CollisionTarget& target_;
  int threads_;
  std::vector<SurfaceSample> samples_;
  std::vector<Eigen::Vector3d> query_mm_;
  std::vector<char> valid_;
  long long query_count_ = 0;
};

}  // namespace thermoform::sim
