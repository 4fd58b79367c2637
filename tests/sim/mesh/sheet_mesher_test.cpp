#include "mesh/sheet_mesher.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

namespace thermoform::sim {
namespace {

TEST(SheetMesher, DefaultWorkingAreaMeetsTheQualityBounds)
{
  const SheetMesh mesh = make_sheet_mesh(110.0, 110.0, 2.0);
  const MeshQuality q = mesh_quality(mesh);
  EXPECT_GE(q.min_angle_deg, 30.0);
  EXPECT_LE(q.max_area_mm2, 2.0 + 1e-12);
  EXPECT_GT(mesh.triangles.rows(), 5000);
  // The clamped boundary is the working area's rim.
  for (Eigen::Index v = 0; v < mesh.rest_mm.rows(); ++v) {
    const bool rim = std::abs(std::abs(mesh.rest_mm(v, 0)) - 55.0) < 1e-9 ||
                     std::abs(std::abs(mesh.rest_mm(v, 1)) - 55.0) < 1e-9;
    EXPECT_EQ(mesh.clamped[static_cast<std::size_t>(v)] != 0, rim);
  }
}

TEST(SheetMesher, TrianglesAreCounterClockwiseAndCoverTheArea)
{
  const SheetMesh mesh = make_sheet_mesh(30.0, 20.0, 0.7);
  double area = 0.0;
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    const Eigen::Vector2d a = mesh.rest_mm.row(mesh.triangles(t, 0));
    const Eigen::Vector2d b = mesh.rest_mm.row(mesh.triangles(t, 1));
    const Eigen::Vector2d c = mesh.rest_mm.row(mesh.triangles(t, 2));
    const double signed_area = 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
    EXPECT_GT(signed_area, 0.0);
    area += signed_area;
  }
  EXPECT_NEAR(area, 600.0, 1e-9);
  EXPECT_GE(mesh_quality(mesh).min_angle_deg, 30.0);
}

TEST(SheetMesher, RejectsNonsense)
{
  EXPECT_THROW(make_sheet_mesh(110.0, 110.0, 0.0), InputError);
  EXPECT_THROW(make_sheet_mesh(110.0, 110.0, std::nan("")), InputError);
  EXPECT_THROW(make_sheet_mesh(-1.0, 110.0, 2.0), InputError);
  EXPECT_THROW(make_sheet_mesh(110.0, 110.0, 1e-6), InputError);
}

}  // namespace
}  // namespace thermoform::sim
