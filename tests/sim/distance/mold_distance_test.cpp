// MoldDistance against analytic shapes and a brute-force closest point.

#include "distance/mold_distance.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "mesh/mold_loader.hpp"
#include "mesh/mold_shapes.hpp"
#include "support/mold_test_meshes.hpp"

using namespace thermoform::sim;
using thermoform::sim::test_meshes::brute_force_distance;

namespace {

constexpr double sphere_radius_mm = 20.0;

/// A fine icosphere (edges ~0.65 mm: chordal error ~0.003 mm) standing on the bed, centre (0, 0, 20).
const Mold& sphere_mold()
{
  static const Mold mold = [] {
    Positions3 vertices;
    Triangles faces;
    test_meshes::icosphere(5, sphere_radius_mm, vertices, faces);
    return place_mold(vertices, faces, {}, MachineProfile{}, "sphere");
  }();
  return mold;
}

const Eigen::Vector3d sphere_centre(0.0, 0.0, sphere_radius_mm);

Eigen::Vector3d random_direction(std::mt19937& rng)
{
  std::normal_distribution<double> normal(0.0, 1.0);
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

/// Signed distance to the paper's truncated cone (r 20 at z 0, r 10 at z 30) in its (r, z) half-plane.
double frustum_signed_distance(const Eigen::Vector3d& p)
{
  const Eigen::Vector2d q(std::hypot(p.x(), p.y()), p.z());
  const std::array<Eigen::Vector2d, 4> polygon = {Eigen::Vector2d(0, 0), Eigen::Vector2d(20, 0),
                                                  Eigen::Vector2d(10, 30), Eigen::Vector2d(0, 30)};
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {  // the axis (3 -> 0) is not a surface
    const Eigen::Vector2d a = polygon[static_cast<std::size_t>(i)];
    const Eigen::Vector2d d = polygon[static_cast<std::size_t>(i + 1)] - a;
    const double t = std::clamp((q - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (q - (a + t * d)).norm());
  }
  const bool inside = q.y() > 0.0 && q.y() < 30.0 && q.x() < 20.0 - q.y() / 3.0;
  return inside ? -best : best;
}

}  // namespace

TEST(MoldDistance, SphereDistanceMatchesTheAnalyticSphereNearTheSurface)
{
  const MoldDistance distance(sphere_mold());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> offset(-2.0, 2.0);
  double worst = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d direction = random_direction(rng);
    const double h = offset(rng);
    const Eigen::Vector3d p = sphere_centre + (sphere_radius_mm + h) * direction;
    const SurfaceSample sample = distance.nearest_on_mold(p);
    worst = std::max(worst, std::abs(sample.signed_distance_mm - h));
  }
  EXPECT_LT(worst, 0.01);
}

TEST(MoldDistance, ClosestPointIsExactAgainstBruteForce)
{
  const Mold& mold = sphere_mold();
  const MoldDistance distance(mold);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> offset(-5.0, 10.0);
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector3d p = sphere_centre + (sphere_radius_mm + offset(rng)) * random_direction(rng);
    const SurfaceSample sample = distance.nearest_on_mold(p);
    EXPECT_NEAR(std::abs(sample.signed_distance_mm), brute_force_distance(mold.vertices_mm, mold.faces, p),
                1e-9);
    // The closest point is on the reported face and |p - closest| is the distance.
    EXPECT_NEAR((p - sample.closest_point_mm).norm(), std::abs(sample.signed_distance_mm), 1e-9);
    ASSERT_GE(sample.mold_face, 0);
    EXPECT_LT(sample.mold_face, mold.faces.rows());
  }
}

TEST(MoldDistance, SignAndNormalOnTheSphere)
{
  const MoldDistance distance(sphere_mold());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> offset(0.02, 8.0);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d direction = random_direction(rng);
    const double h = offset(rng);
    const SurfaceSample outside =
        distance.nearest_on_mold(sphere_centre + (sphere_radius_mm + h) * direction);
    const SurfaceSample inside = distance.nearest_on_mold(sphere_centre + (sphere_radius_mm - h) * direction);
    EXPECT_GT(outside.signed_distance_mm, 0.0);
    EXPECT_LT(inside.signed_distance_mm, 0.0);
    // The outward normal is the radial direction, both outside and inside.
    EXPECT_NEAR(outside.normal.norm(), 1.0, 1e-12);
    EXPECT_GT(outside.normal.dot(direction), 0.999);
    EXPECT_GT(inside.normal.dot(direction), 0.99);
  }
}

TEST(MoldDistance, NormalIsTheGradientOfTheSignedDistance)
{
  const Mold cone = make_truncated_cone();
  const MoldDistance distance(cone);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> coordinate(-30.0, 30.0);
  std::uniform_real_distribution<double> height(0.5, 40.0);
  const double step = 1e-5;
  int checked = 0;
  for (int i = 0; i < 400; ++i) {
    const Eigen::Vector3d p(coordinate(rng), coordinate(rng), height(rng));
    const SurfaceSample sample = distance.nearest_on_mold(p);
    if (std::abs(sample.signed_distance_mm) < 0.05) {
      continue;
    }
    Eigen::Vector3d gradient;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      dp[k] = step;
      gradient[k] = (distance.nearest_on_mold(p + dp).signed_distance_mm -
                     distance.nearest_on_mold(p - dp).signed_distance_mm) /
                    (2.0 * step);
    }
    // Skip the medial axis inside, where the gradient jumps.
    if (std::abs(gradient.norm() - 1.0) > 1e-3) {
      continue;
    }
    EXPECT_GT(gradient.dot(sample.normal), 0.9999) << p.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 300);
}

TEST(MoldDistance, TruncatedConeMatchesTheAnalyticFrustum)
{
  const MoldDistance distance(make_truncated_cone());
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi);
  std::uniform_real_distribution<double> along(0.0, 1.0);
  std::uniform_real_distribution<double> offset(-1.0, 1.0);
  const Eigen::Vector2d side_normal = Eigen::Vector2d(30.0, 10.0).normalized();
  double worst = 0.0;
  for (int i = 0; i < 2000; ++i) {
    // Points within 1 mm of the lateral surface, away from the rims.
    const double s = 0.1 + 0.8 * along(rng);
    const Eigen::Vector2d on_side(20.0 - 10.0 * s, 30.0 * s);
    const Eigen::Vector2d q = on_side + offset(rng) * side_normal;
    const double a = angle(rng);
    const Eigen::Vector3d p(q.x() * std::cos(a), q.x() * std::sin(a), q.y());
    worst = std::max(worst,
                     std::abs(distance.nearest_on_mold(p).signed_distance_mm - frustum_signed_distance(p)));
  }
  EXPECT_LT(worst, 0.01);
}

TEST(MoldDistance, InsideOutsideAgreesWithTheFrustumEverywhere)
{
  const MoldDistance distance(make_truncated_cone());
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> coordinate(-25.0, 25.0);
  std::uniform_real_distribution<double> height(-0.0, 35.0);
  int tested = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d p(coordinate(rng), coordinate(rng), height(rng));
    const double expected = frustum_signed_distance(p);
    if (std::abs(expected) < 0.02) {
      continue;
    }
    EXPECT_EQ(distance.nearest_on_mold(p).signed_distance_mm > 0.0, expected > 0.0) << p.transpose();
    ++tested;
  }
  EXPECT_GT(tested, 2500);
}

TEST(MoldDistance, TheBedPlaneIsNearestAwayFromTheMold)
{
  const MoldDistance distance(make_truncated_cone());
  const SurfaceSample above = distance.nearest(Eigen::Vector3d(45.0, -40.0, 2.5));
  EXPECT_EQ(above.mold_face, -1);
  EXPECT_DOUBLE_EQ(above.signed_distance_mm, 2.5);
  EXPECT_EQ(above.closest_point_mm, Eigen::Vector3d(45.0, -40.0, 0.0));
  EXPECT_EQ(above.normal, Eigen::Vector3d::UnitZ());
  const SurfaceSample below = distance.nearest(Eigen::Vector3d(45.0, -40.0, -1.0));
  EXPECT_EQ(below.mold_face, -1);
  EXPECT_DOUBLE_EQ(below.signed_distance_mm, -1.0);
  // Above the cone's top the mold is nearer than the bed.
  const SurfaceSample top = distance.nearest(Eigen::Vector3d(1.0, 2.0, 31.0));
  EXPECT_GE(top.mold_face, 0);
  EXPECT_NEAR(top.signed_distance_mm, 1.0, 1e-9);
  EXPECT_NEAR(top.normal.z(), 1.0, 1e-9);
}

TEST(MoldDistance, OnTheSurfaceTheNormalIsThePseudoNormal)
{
  const MoldDistance distance(make_truncated_cone());
  // A point exactly on the top rim edge: distance 0, normal between up and the side's outward normal.
  const SurfaceSample rim = distance.nearest_on_mold(Eigen::Vector3d(10.0, 0.0, 30.0));
  EXPECT_NEAR(rim.signed_distance_mm, 0.0, 1e-12);
  EXPECT_NEAR(rim.normal.norm(), 1.0, 1e-12);
  EXPECT_GT(rim.normal.z(), 0.0);
  EXPECT_GT(rim.normal.x(), 0.0);
  const SurfaceSample top = distance.nearest_on_mold(Eigen::Vector3d(2.0, 3.0, 30.0));
  EXPECT_NEAR(top.normal.z(), 1.0, 1e-12);
}

TEST(MoldDistance, BatchQueryEqualsSingleQueries)
{
  const MoldDistance distance(sphere_mold());
  std::mt19937 rng(19);
  std::uniform_real_distribution<double> coordinate(-40.0, 40.0);
  Positions3 points(5000, 3);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    points.row(i) << coordinate(rng), coordinate(rng), coordinate(rng) + 20.0;
  }
  std::vector<SurfaceSample> batch;
  distance.nearest_all(points, batch);
  ASSERT_EQ(batch.size(), static_cast<std::size_t>(points.rows()));
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const SurfaceSample single = distance.nearest(points.row(i).transpose());
    ASSERT_EQ(batch[static_cast<std::size_t>(i)].signed_distance_mm, single.signed_distance_mm);
    ASSERT_EQ(batch[static_cast<std::size_t>(i)].mold_face, single.mold_face);
  }
}

TEST(MoldDistance, HintsChangeSpeedNotAnswers)
{
  const Mold& mold = sphere_mold();
  const MoldDistance distance(mold);
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> coordinate(-45.0, 45.0);
  std::uniform_int_distribution<int> any_face(0, static_cast<int>(mold.faces.rows()) - 1);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d p(coordinate(rng), coordinate(rng), coordinate(rng) + 20.0);
    const SurfaceSample plain = distance.nearest(p);
    // Any face works as a hint, even one on the far side.
    const SurfaceSample hinted = distance.nearest_from(p, any_face(rng));
    EXPECT_NEAR(hinted.signed_distance_mm, plain.signed_distance_mm, 1e-12);
    EXPECT_NEAR((hinted.closest_point_mm - plain.closest_point_mm).norm(), 0.0, 1e-9);
  }
  // nearest_all reuses the faces left in `out` by a previous call as hints.
  Positions3 points(3000, 3);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    points.row(i) << coordinate(rng), coordinate(rng), coordinate(rng) + 20.0;
  }
  std::vector<SurfaceSample> out;
  distance.nearest_all(points, out);
  points.array() += 0.3;
  distance.nearest_all(points, out);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const SurfaceSample fresh = distance.nearest(points.row(i).transpose());
    ASSERT_NEAR(out[static_cast<std::size_t>(i)].signed_distance_mm, fresh.signed_distance_mm, 1e-12);
  }
}

TEST(MoldDistance, BesideTheMoldAndLowTheBedWinsWithoutAMoldQuery)
{
  // The bed shortcut must agree with the full comparison right at the mold's foot.
  const MoldDistance distance(make_truncated_cone());
  for (double x : {20.05, 20.5, 25.0, 54.0}) {
    for (double z : {-0.5, 0.0, 0.01, 0.4, 3.0}) {
      const Eigen::Vector3d p(x, 0.0, z);
      const SurfaceSample sample = distance.nearest(p);
      const SurfaceSample mold = distance.nearest_on_mold(p);
      EXPECT_DOUBLE_EQ(sample.signed_distance_mm, std::min(z, mold.signed_distance_mm)) << x << " " << z;
    }
  }
}
