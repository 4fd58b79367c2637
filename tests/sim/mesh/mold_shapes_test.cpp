// Generated molds: closed, genus 0, placed, with the geometry they promise.

#include "mesh/mold_shapes.hpp"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "distance/mold_distance.hpp"
#include "support/mold_test_meshes.hpp"

using namespace thermoform::sim;
using test_meshes::enclosed_volume;

namespace {

/// The longest edge between vertices above `above_z`, measured in x-y (the grid) or in 3D.
double longest_top_edge(const Mold& mold, double above_z, bool horizontal)
{
  double longest = 0.0;
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(f, k));
      const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(f, (k + 1) % 3));
      if (a.z() > above_z && b.z() > above_z) {
        longest = std::max(longest, horizontal ? (a - b).head<2>().norm() : (a - b).norm());
      }
    }
  }
  return longest;
}

/// Height of the mold's top surface above (x, y): where the signed distance changes sign on the
/// vertical line (the top is a height field), found by bisection between z = 0.5 and `from_z`.
double surface_height(const MoldDistance& distance, double x, double y, double from_z)
{
  double inside = 0.5;
  double outside = from_z;
  for (int i = 0; i < 60; ++i) {
    const double middle = 0.5 * (inside + outside);
    (distance.nearest_on_mold(Eigen::Vector3d(x, y, middle)).signed_distance_mm < 0.0 ? inside : outside) =
        middle;
  }
  return 0.5 * (inside + outside);
}

}  // namespace

TEST(MoldShapes, TruncatedConeIsThePapersCone)
{
  const Mold cone = make_truncated_cone();
  EXPECT_EQ(cone.closing_faces_begin, -1);
  EXPECT_NEAR(cone.vertices_mm.col(2).minCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(cone.vertices_mm.col(2).maxCoeff(), 30.0, 1e-12);
  EXPECT_NEAR(cone.vertices_mm.col(0).maxCoeff(), 20.0, 1e-12);
  // The polygonal frustum's volume, with 128 sides: V = h/3 (A_bottom + sqrt(A_b A_t) + A_top).
  const double polygon_area_per_r2 = 0.5 * 128 * std::sin(2 * std::numbers::pi / 128);
  const double bottom = polygon_area_per_r2 * 400.0;
  const double top = polygon_area_per_r2 * 100.0;
  EXPECT_NEAR(enclosed_volume(cone.vertices_mm, cone.faces), 10.0 * (bottom + std::sqrt(bottom * top) + top),
              1e-6);
  EXPECT_THROW((void)make_truncated_cone(30, 10, 20, 2), std::invalid_argument);
  EXPECT_THROW((void)make_truncated_cone(-1), std::invalid_argument);
}

TEST(MoldShapes, ATooTallConeDoesNotFitTheMachine)
{
  EXPECT_THROW((void)make_truncated_cone(60.0), InputError);
}

TEST(MoldShapes, BlockWithNestedDents)
{
  // One wide shallow dent with two deeper small dents inside it, and a lone dent.
  const std::vector<Dent> dents = {{0, 0, 12, 2}, {-5, 0, 3, 1.5}, {5, 0, 3, 1}, {-20, 15, 4, 2}};
  const Mold block = make_block_with_dents(60, 50, 20, dents);
  EXPECT_NEAR(block.vertices_mm.col(2).maxCoeff(), 20.0, 1e-12);
  EXPECT_LE(longest_top_edge(block, 15.0, true), 0.5 * std::sqrt(2.0) + 1e-9);  // grid cell diagonal
  EXPECT_LE(longest_top_edge(block, 15.0, false), 1.1);                         // steeper in the dents
  const MoldDistance distance(block);
  EXPECT_NEAR(surface_height(distance, 20, -20, 30), 20.0, 1e-9);  // flat top away from dents
  EXPECT_NEAR(surface_height(distance, -20, 15, 30), 18.0, 0.01);
  // Depths add: the sub-dents are cut into the wide dent's floor.
  const double wide_sphere = (12.0 * 12.0 + 2.0 * 2.0) / (2 * 2.0);
  const double wide_at_5 = std::sqrt(wide_sphere * wide_sphere - 25.0) - (wide_sphere - 2.0);
  EXPECT_NEAR(surface_height(distance, 0, 0, 30), 18.0, 0.01);
  EXPECT_NEAR(surface_height(distance, -5, 0, 30), 20.0 - wide_at_5 - 1.5, 0.01);
  EXPECT_NEAR(surface_height(distance, 5, 0, 30), 20.0 - wide_at_5 - 1.0, 0.01);
  // The volume removed is the caps' volume (pi d (3 a^2 + d^2) / 6 each), to the grid's accuracy.
  double caps = 0.0;
  for (const auto& dent : dents) {
    caps += std::numbers::pi * dent.depth_mm *
            (3 * dent.radius_mm * dent.radius_mm + dent.depth_mm * dent.depth_mm) / 6;
  }
  EXPECT_NEAR(enclosed_volume(block.vertices_mm, block.faces), 60.0 * 50.0 * 20.0 - caps, 0.005 * caps);
}

TEST(MoldShapes, DentArgumentsAreChecked)
{
  EXPECT_THROW((void)make_block_with_dents(30, 30, 5, {{0, 0, 5, 3}, {0, 0, 2, 2.5}}), std::invalid_argument);
  EXPECT_THROW((void)make_block_with_dents(30, 30, 10, {{0, 0, 2, 3}}), std::invalid_argument);
  EXPECT_THROW((void)make_block_with_dents(0, 30, 10, {}), std::invalid_argument);
}

TEST(MoldShapes, BumpFieldTrapsLessThanOneCubicMillimetrePerCell)
{
  const double air = bump_field_cell_air_mm3(1.5, 0.6, 0.3);
  EXPECT_LT(air, 1.0);
  EXPECT_GT(air, 0.0);
  EXPECT_NEAR(air, 1.5 * 1.5 * 0.3 - std::numbers::pi * 0.3 * (3 * 0.36 + 0.09) / 6, 1e-12);
  const Mold field = make_bump_field(12, 9);
  const MoldDistance distance(field);
  EXPECT_NEAR(field.vertices_mm.col(2).maxCoeff(), 10.3, 1e-9);
  // 8 x 6 bumps centred on the block: one at (+-0.75, +-0.75), none at the centre cross-lines between them.
  EXPECT_NEAR(surface_height(distance, 0.75, 0.75, 20), 10.3, 1e-6);
  EXPECT_NEAR(surface_height(distance, 0.0, 0.0, 20), 10.0, 1e-9);
  EXPECT_NEAR(surface_height(distance, -5.25, 3.75, 20), 10.3, 1e-6);
  EXPECT_GT(enclosed_volume(field.vertices_mm, field.faces), 12 * 9 * 10.0);
}
