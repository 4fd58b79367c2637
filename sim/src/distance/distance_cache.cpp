#include "distance/distance_cache.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "parallel/parallel_for.hpp"

namespace thermoform::sim {

DistanceCache::DistanceCache(const CollisionTarget& target, int vertex_count, int threads)
    : target_(target),
      threads_(threads),
      samples_(static_cast<std::size_t>(vertex_count)),
      query_mm_(static_cast<std::size_t>(vertex_count), Eigen::Vector3d::Zero()),
      valid_(static_cast<std::size_t>(vertex_count), 0)
{
}

int DistanceCache::update(const Positions3& x, const std::vector<char>& mask, double radius_mm)
{
  const int n = static_cast<int>(x.rows());
  std::vector<int> per_piece(static_cast<std::size_t>(std::max(threads_, 1)), 0);
  parallel_for(n, threads_, [&](int begin, int end, int piece) {
    int queries = 0;
    for (int v = begin; v < end; ++v) {
      if (mask[v] == 0) {
        continue;
      }
      const Eigen::Vector3d p = x.row(v).transpose();
      if (valid_[v] != 0 && (query_mm_[v] == p || distance_lower_bound(v, p) >= radius_mm)) {
        continue;
      }
      samples_[v] = target_.nearest_from(p, valid_[v] != 0 ? samples_[v].mold_face : -1);
      query_mm_[v] = p;
      valid_[v] = 1;
      ++queries;
    }
    per_piece[static_cast<std::size_t>(piece)] = queries;
  });
  int total = 0;
  for (int q : per_piece) {
    total += q;
  }
  query_count_ += total;
  return total;
}

const SurfaceSample& DistanceCache::refresh(int v, const Eigen::Vector3d& point_mm)
{
  samples_[v] = target_.nearest_from(point_mm, valid_[v] != 0 ? samples_[v].mold_face : -1);
  query_mm_[v] = point_mm;
  valid_[v] = 1;
  ++query_count_;
  return samples_[v];
}

double DistanceCache::distance_lower_bound(int v, const Eigen::Vector3d& point_mm) const
{
  if (valid_[v] == 0) {
    return -std::numeric_limits<double>::infinity();
  }
  return samples_[v].signed_distance_mm - (point_mm - query_mm_[v]).norm();
}

double DistanceCache::unsigned_lower_bound(int v, const Eigen::Vector3d& point_mm) const
{
  if (valid_[v] == 0) {
    return 0.0;
  }
  return std::max(0.0, std::abs(samples_[v].signed_distance_mm) - (point_mm - query_mm_[v]).norm());
}

}  // namespace thermoform::sim
