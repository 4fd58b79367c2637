// The simulation's formability rules on sheets whose formed state the test sets: each rule fires on
// what it is about, joins a patch into one finding at its worst triangle, and leaves the rest alone.

#include "formability/simulation_findings.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "distance/mold_distance.hpp"
#include "mesh/mold_shapes.hpp"
#include "mesh/sheet_mesher.hpp"

namespace thermoform::sim {
namespace {

/// A 20 x 20 x 10 mm block on the paper's machine under a flat sheet held `height_mm` above the bed:
/// nothing attached, nothing stretched, the full thickness everywhere.
struct Scene {
  MachineProfile machine;
  MaterialProfile material;
  Mold mold = make_block_with_dents(20.0, 20.0, 10.0, {}, machine);
  MoldDistance target{mold};
  FormedSheet formed;

  explicit Scene(double height_mm = 30.0)
  {
    formed.sheet = make_sheet_mesh(machine.working_area_x_mm, machine.working_area_y_mm, 4.0);
    const auto nv = formed.sheet.rest_mm.rows();
    formed.positions_mm.resize(nv, 3);
    formed.positions_mm.leftCols<2>() = formed.sheet.rest_mm;
    formed.positions_mm.col(2).setConstant(height_mm);
    formed.attached_step.assign(static_cast<std::size_t>(nv), -1);
    const auto nt = formed.sheet.triangles.rows();
    formed.area_ratio = Eigen::VectorXd::Ones(nt);
    formed.thickness_mm = Eigen::VectorXd::Constant(nt, material.thickness_mm);
  }

  [[nodiscard]] FormedResult result() const { return {mold, target, formed, machine, material}; }

  /// Triangles whose rest centroid lies within `radius_mm` of (x, y).
  [[nodiscard]] std::vector<Eigen::Index> triangles_near(double x, double y, double radius_mm) const
  {
    std::vector<Eigen::Index> out;
    for (Eigen::Index t = 0; t < formed.sheet.triangles.rows(); ++t) {
      const Eigen::Vector2d c = (formed.sheet.rest_mm.row(formed.sheet.triangles(t, 0)) +
                                 formed.sheet.rest_mm.row(formed.sheet.triangles(t, 1)) +
                                 formed.sheet.rest_mm.row(formed.sheet.triangles(t, 2)))
                                    .transpose() /
                                3.0;
      if ((c - Eigen::Vector2d(x, y)).norm() < radius_mm) {
        out.push_back(t);
      }
    }
    return out;
  }
};

std::vector<FormabilityFinding> of_kind(const std::vector<FormabilityFinding>& all, const std::string& kind)
{
  std::vector<FormabilityFinding> out;
  std::copy_if(all.begin(), all.end(), std::back_inserter(out),
               [&](const FormabilityFinding& f) { return f.kind == kind; });
  return out;
}

TEST(SimulationFindings, ThinPatchesAreOneFindingEachAtTheirThinnestTriangle)
{
  Scene scene;
  const auto left = scene.triangles_near(-30.0, 0.0, 5.0);
  const auto right = scene.triangles_near(30.0, 0.0, 3.0);
  ASSERT_GT(left.size(), 3u);
  for (const Eigen::Index t : left) {
    scene.formed.thickness_mm[t] = 0.3;
  }
  scene.formed.thickness_mm[left[2]] = 0.2;
  for (const Eigen::Index t : right) {
    scene.formed.thickness_mm[t] = 0.34;
  }
  const auto thin = of_kind(simulation_findings(scene.result()), "thin_sheet");
  ASSERT_EQ(thin.size(), 2u);
  // The thinner patch's finding; worst sorts by area within a kind, so find it by value.
  const auto worst = std::min_element(thin.begin(), thin.end(),
                                      [](const auto& a, const auto& b) { return a.measured < b.measured; });
  EXPECT_DOUBLE_EQ(worst->measured, 0.2);
  EXPECT_DOUBLE_EQ(worst->threshold, 0.35);
  EXPECT_EQ(worst->faces, static_cast<int>(left.size()));
  EXPECT_NEAR(worst->position_mm.x(), -30.0, 5.0);
  EXPECT_EQ(worst->severity, FindingSeverity::warning);
  // The machine's rule moves the limit: at 0.25 h0 only the 0.2 mm triangle is thin.
  scene.machine.formability.min_thickness_fraction = 0.25;
  const auto strict = of_kind(simulation_findings(scene.result()), "thin_sheet");
  ASSERT_EQ(strict.size(), 1u);
  EXPECT_EQ(strict[0].faces, 1);
}

TEST(SimulationFindings, GatheredSheetIsAWebOnlyWhereItStandsFree)
{
  Scene free_sheet(30.0);
  for (const Eigen::Index t : free_sheet.triangles_near(35.0, 35.0, 4.0)) {
    free_sheet.formed.area_ratio[t] = 0.3;
  }
  // Compressed but not folded: 0.6 is wrinkles, not a web.
  for (const Eigen::Index t : free_sheet.triangles_near(-35.0, -35.0, 4.0)) {
    free_sheet.formed.area_ratio[t] = 0.6;
  }
  const auto webs = of_kind(simulation_findings(free_sheet.result()), "web");
  ASSERT_EQ(webs.size(), 1u);
  EXPECT_NEAR(webs[0].measured, 0.3, 1e-12);
  EXPECT_NEAR(webs[0].position_mm.x(), 35.0, 4.0);
  EXPECT_NEAR(webs[0].position_mm.z(), 30.0, 1e-9);

  // The same gathered patch lying on the bed (mid-surface h0/2 above it) is pressed flat: no web.
  Scene on_bed(0.5);
  for (const Eigen::Index t : on_bed.triangles_near(35.0, 35.0, 4.0)) {
    on_bed.formed.area_ratio[t] = 0.3;
  }
  EXPECT_TRUE(of_kind(simulation_findings(on_bed.result()), "web").empty());
}

TEST(SimulationFindings, ModelSurfaceFarFromTheSheetIsUnreachedAndBridged)
{
  // The sheet flat over the block's top (mid-surface 0.5 mm above it): the top is reached, the walls
  // are not (the sheet spans from the top edge straight out).
  Scene scene(10.5);
  const auto unreached = of_kind(simulation_findings(scene.result()), "unreached");
  ASSERT_FALSE(unreached.empty());
  double area = 0.0;
  for (const FormabilityFinding& f : unreached) {
    EXPECT_LT(f.position_mm.z(), 10.0 - 1e-9) << f.message;  // walls only, never the top
    EXPECT_GT(f.measured, f.threshold);
    EXPECT_NE(f.message.find("bridges"), std::string::npos) << f.message;
    area += f.area_mm2;
  }
  // The four walls above the 2 mm corner allowance are 4 x 20 x 10 mm^2; whole facets count, so the
  // total lies between the walls above the allowance and the whole walls.
  EXPECT_GT(area, 4 * 20.0 * 8.0 * 0.5);
  EXPECT_LE(area, 4 * 20.0 * 10.0 + 1e-6);

  // Lowered onto the bed around the block (every vertex at the mold's surface + h0/2): nothing unreached.
  Scene draped(10.5);
  for (Eigen::Index v = 0; v < draped.formed.positions_mm.rows(); ++v) {
    const Eigen::Vector3d p = draped.formed.positions_mm.row(v).transpose();
    const bool over_block = std::abs(p.x()) <= 10.0 && std::abs(p.y()) <= 10.0;
    draped.formed.positions_mm(v, 2) = over_block ? 10.5 : 0.5;
  }
  // A coarse sheet cannot follow the walls; what matters is the top and the bed are reached, so only
  // wall facets may be reported.
  for (const FormabilityFinding& f : of_kind(simulation_findings(draped.result()), "unreached")) {
    EXPECT_LT(f.position_mm.z(), 10.0 - 1e-9) << f.message;
  }
}

TEST(SimulationFindings, PocketsThatNeedAVentAndHaveNoneAreUnvented)
{
  Scene scene;
  AirPocketForest forest;
  forest.pockets.resize(3);
  for (int id = 0; id < 3; ++id) {
    AirPocket& p = forest.pockets[static_cast<std::size_t>(id)];
    p.id = id;
    p.kept = true;
    p.closed = true;
    p.merged_volume_mm3 = 10.0 * (id + 1);
    p.vent_vertex = 0;
    p.vent_point_mm = Eigen::Vector3d(5.0 * id, 0.0, 10.0);
  }
  forest.pockets[2].plate_vented = true;
  VentPlan vents;
  vents.vents.push_back(Vent{});
  vents.vents.back().pocket_id = 0;
  FormedResult result = scene.result();
  result.forest = &forest;
  result.vents = &vents;
  const auto unvented = of_kind(simulation_findings(result), "unvented_pocket");
  ASSERT_EQ(unvented.size(), 1u);  // pocket 0 has its vent, pocket 2 drains through the plate
  EXPECT_DOUBLE_EQ(unvented[0].measured, 20.0);
  EXPECT_DOUBLE_EQ(unvented[0].position_mm.x(), 5.0);
  EXPECT_NE(unvented[0].message.find("air pocket 1"), std::string::npos) << unvented[0].message;
  // Without a forest (no pockets tracked) there is nothing to say.
  EXPECT_TRUE(of_kind(simulation_findings(scene.result()), "unvented_pocket").empty());
}

TEST(SimulationFindings, ClampedPatternPixelsAreStretchBeyondCompensation)
{
  Scene scene;
  const auto patch = scene.triangles_near(0.0, 0.0, 3.0);
  ASSERT_FALSE(patch.empty());
  for (const Eigen::Index t : patch) {
    scene.formed.area_ratio[t] = 9.0;
  }
  Pattern pattern;
  pattern.dpi = 25.4;  // 1 mm pixels
  pattern.width_px = 10;
  pattern.height_px = 1;
  pattern.cmyk.assign(4 * 10, 0.5F);
  pattern.covered.assign(10, 1);
  pattern.area_ratio.assign(10, 1.0F);
  // Six pixels elsewhere at an ordinary density, four on the stretched patch at the clamp.
  pattern.triangle.assign(10, static_cast<int>(scene.triangles_near(40.0, 40.0, 2.0).front()));
  for (int p = 0; p < 4; ++p) {
    pattern.triangle[static_cast<std::size_t>(p)] = static_cast<int>(patch[0]);
    pattern.cmyk[static_cast<std::size_t>(4 * p + 1)] = 2.0F;  // magenta at the clamp of 2 passes
  }
  pattern.clamped_pixels = 4;
  FormedResult result = scene.result();
  result.pattern = &pattern;
  result.max_passes = 2;
  const auto beyond = of_kind(simulation_findings(result), "stretch_beyond_compensation");
  ASSERT_EQ(beyond.size(), 1u);
  EXPECT_DOUBLE_EQ(beyond[0].area_mm2, 4.0);  // four 1 mm pixels
  EXPECT_DOUBLE_EQ(beyond[0].measured, 9.0);
  EXPECT_NEAR(std::hypot(beyond[0].position_mm.x(), beyond[0].position_mm.y()), 0.0, 3.0);
  // No clamped pixel, no finding.
  pattern.clamped_pixels = 0;
  EXPECT_TRUE(of_kind(simulation_findings(result), "stretch_beyond_compensation").empty());
}

}  // namespace
}  // namespace thermoform::sim
