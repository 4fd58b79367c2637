// Air pockets, vents and the pattern through the real simulation on generated molds.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>

#include <gtest/gtest.h>

#include "distance/mold_distance.hpp"
#include "forming/simulation.hpp"
#include "mesh/mold_shapes.hpp"
#include "mesh/sheet_mesher.hpp"
#include "pattern/pattern.hpp"
#include "pockets/air_pockets.hpp"
#include "pockets/vents.hpp"

namespace thermoform::sim {
namespace {

struct Formed {
  SheetMesh sheet;
  SimulationResult result;
  AirPocketForest forest;
  VentPlan vents;
  double seconds = 0.0;
  double tracker_seconds = 0.0;
};

MaterialProfile material()
{
  MaterialProfile m;
  m.name = "pe-1mm";
  return m;
}

Formed form(const Mold& mold, double sheet_triangle_area_mm2 = 2.0,
            const MaterialProfile& sheet_material = material(), const SimulationSettings& settings = {})
{
  MachineProfile machine;
  const MoldDistance distance(mold);
  const SheetMesh sheet =
      make_sheet_mesh(machine.working_area_x_mm, machine.working_area_y_mm, sheet_triangle_area_mm2);
  AirPocketTracker tracker(sheet);
  Simulation simulation(sheet, distance, sheet_material, machine, settings);
  simulation.add_observer(&tracker);
  const auto start = std::chrono::steady_clock::now();
  Formed f{sheet, simulation.run(), {}, {}, 0.0, 0.0};
  f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  f.tracker_seconds = tracker.seconds();
  f.forest = tracker.forest(f.result.formed.positions_mm);
  mark_plate_vented(f.forest, sheet.triangles, f.result.formed.positions_mm, machine.plate_hole_pitch_mm,
                    machine.working_area_x_mm, machine.working_area_y_mm, distance);
  measure_pocket_gaps(f.forest, distance);
  merge_small_pockets(f.forest, 1.0, sliver_gap_mm(sheet_material.thickness_mm));
  f.vents = place_vents(f.forest, f.result.formed.positions_mm, distance, machine, mold.placement);
  std::printf("simulation %.1f s (tracker %.3f s), attached %.3f, %d pockets raw, %d kept, %zu vents\n",
              f.seconds, f.tracker_seconds, f.result.attached_fraction, f.forest.raw_count(),
              f.forest.kept_count(), f.vents.vents.size());
  for (int id : f.forest.vent_leaves()) {
    const AirPocket& p = f.forest.pockets[id];
    const Eigen::Vector3d at = f.result.formed.positions_mm.row(p.vent_vertex).transpose();
    std::printf(
        "  pocket %d: steps %d..%d, %.2f mm^3 (merged), gap %.2f mm, %zu triangles, plate %d, closes at "
        "(%.1f "
        "%.1f %.1f)\n",
        id, p.birth_step, p.death_step, p.merged_volume_mm3, p.subtree_gap_mm, p.triangles.size(),
        p.plate_vented ? 1 : 0, at.x(), at.y(), at.z());
  }
  for (const AirPocket& p : f.forest.pockets) {
    if (p.parent < 0 && p.volume_mm3 >= 1.0) {
      std::printf("  root %d: %.2f mm^3, gap %.2f mm, %s\n", p.id, p.merged_volume_mm3, p.subtree_gap_mm,
                  p.kept ? "kept" : "dropped");
    }
  }
  return f;
}

double cap_volume(double rim_mm, double depth_mm)
{
  return std::numbers::pi * depth_mm / 6.0 * (3 * rim_mm * rim_mm + depth_mm * depth_mm);
}

TEST(PocketDents, OneDentOneVentAtItsDeepestPoint)
{
  const double height = 15.0;
  const Mold mold = make_block_with_dents(40, 40, height, {Dent{0.0, 0.0, 10.0, 3.0}});
  const Formed f = form(mold);
  ASSERT_EQ(f.vents.vents.size(), 1u);
  const Vent& v = f.vents.vents[0];
  const Eigen::Vector3d deepest(0.0, 0.0, height - 3.0);
  EXPECT_LT((v.position_mm - deepest).norm(), 1.0) << v.position_mm.transpose();
  EXPECT_GT(v.normal.z(), 0.9);
  // The dent's air (its whole tree: it may split near the bottom), against the analytic cap volume.
  int root = v.pocket_id;
  while (f.forest.pockets[root].parent >= 0) {
    root = f.forest.pockets[root].parent;
  }
  double tree = 0.0;
  std::vector<int> stack{root};
  while (!stack.empty()) {
    const AirPocket& p = f.forest.pockets[stack.back()];
    stack.pop_back();
    tree += p.volume_mm3;
    stack.insert(stack.end(), p.children.begin(), p.children.end());
  }
  // The sheet sags into the dent before its rim seals, so the trapped air is the
  // volume between the sheet at the pocket's birth and the sheet resting on the dent: integrate that
  // analytically over the root's region (x-y projection of its birth triangles).
  const AirPocket& r = f.forest.pockets[root];
  const double sphere_r = (10.0 * 10.0 + 3.0 * 3.0) / (2 * 3.0);
  auto floor_z = [&](double x, double y) {
    const double r2 = x * x + y * y;
    return r2 >= 100.0 ? height : height - (std::sqrt(sphere_r * sphere_r - r2) - (sphere_r - 3.0));
  };
  std::map<int, Eigen::Index> row;
  for (std::size_t i = 0; i < r.region_vertices.size(); ++i) {
    row[r.region_vertices[i]] = static_cast<Eigen::Index>(i);
  }
  double below_sheet = 0.0;
  for (int t : r.triangles) {
    Eigen::Vector3d p[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = r.birth_positions_mm.row(row.at(f.sheet.triangles(t, k))).transpose();
    }
    // 16 sub-triangle samples per triangle: the sheet is linear on it, the floor is not.
    constexpr int kSub = 4;
    const double area = 0.5 * std::abs((p[1] - p[0]).head<2>().x() * (p[2] - p[0]).head<2>().y() -
                                       (p[1] - p[0]).head<2>().y() * (p[2] - p[0]).head<2>().x());
    for (int i = 0; i < kSub; ++i) {
      for (int j = 0; j < kSub - i; ++j) {
        for (int up = 0; up < (j < kSub - i - 1 ? 2 : 1); ++up) {
          const double a = (i + (up ? 2.0 / 3 : 1.0 / 3)) / kSub;
          const double b = (j + (up ? 2.0 / 3 : 1.0 / 3)) / kSub;
          const Eigen::Vector3d q = p[0] + a * (p[1] - p[0]) + b * (p[2] - p[0]);
          // The formed sheet's mid-surface rests half a thickness above the mold.
          const double rest_z = floor_z(q.x(), q.y()) + 0.5 * material().thickness_mm;
          below_sheet += std::max(0.0, q.z() - rest_z) * area / (kSub * kSub);
        }
      }
    }
  }
  std::printf(
      "dent tree volume %.1f mm^3, analytic air below the sheet at birth %.1f mm^3, whole cap %.1f mm^3\n",
      tree, below_sheet, cap_volume(10.0, 3.0));
  EXPECT_NEAR(tree, below_sheet, 0.1 * below_sheet);
  // And against the dent's analytic volume in the mid-surface frame (see
  // RoughMoldTrapsTheDentsAnalyticVolume): the smooth sheet slides a little before the rim seals but stays
  // flat over the dent.
  const double mid_sphere = sphere_r - 0.5 * material().thickness_mm;
  const double mid_cap = std::numbers::pi * 3.0 * 3.0 * (3 * mid_sphere - 3.0) / 3.0;
  EXPECT_NEAR(tree, mid_cap, 0.1 * mid_cap);
  EXPECT_GT(tree, 0.6 * cap_volume(10.0, 3.0));
  EXPECT_LT(tree, 1.05 * cap_volume(10.0, 3.0));
  EXPECT_LT(f.tracker_seconds, 0.1 * f.result.vacuum.seconds)
      << "tracking must not dominate the vacuum stage";
}

double tree_volume_mm3(const AirPocketForest& forest, int root)
{
  double tree = 0.0;
  std::vector<int> stack{root};
  while (!stack.empty()) {
    const AirPocket& p = forest.pockets[static_cast<std::size_t>(stack.back())];
    stack.pop_back();
    tree += p.volume_mm3;
    stack.insert(stack.end(), p.children.begin(), p.children.end());
  }
  return tree;
}

// The "pocket volume against the analytic volume of a simple dent".
// On a rough (stick-on-touch) mold the flat sheet lands on the block's flat
// top all at once and sticks there, which seals the dent before the sheet can
// sag into it, so the trapped air is the dent itself. In the mid-surface's
// frame: the mid-surface is flat at H + h0/2 when the pocket forms and ends
// h0/2 above the dent floor, i.e. on the sphere of radius R - h0/2 about the
// dent's centre. That is a cap of the same depth d cut from the smaller
// sphere, V = pi d^2 (3 (R - h0/2) - d) / 3: the dent's cap volume
// pi d^2 (3 R - d) / 3 minus pi d^2 h0 / 2 (485.4 - 14.1 = 471.2 mm^3 here).
// Loading steps of 0.5 mm, not the default 2 mm: with 2 mm the sheet over the
// dent sags up to 0.9 mm below the top face in the step it lands (the free
// sheet moves with the clip until its rim sticks), so less air is trapped
// (317 mm^3) although the vent is still right (next test).
TEST(PocketDents, RoughMoldTrapsTheDentsAnalyticVolume)
{
  const double height = 6.0, rim = 10.0, depth = 3.0;
  const Mold mold = make_block_with_dents(40, 40, height, {Dent{0.0, 0.0, rim, depth}});
  MaterialProfile rough = material();
  rough.name = "pe-1mm-rough";
  rough.surface = MoldSurface::rough;
  SimulationSettings settings;
  settings.loading_step_mm = 0.5;
  const Formed f = form(mold, 2.0, rough, settings);
  ASSERT_EQ(f.vents.vents.size(), 1u);
  EXPECT_LT((f.vents.vents[0].position_mm - Eigen::Vector3d(0.0, 0.0, height - depth)).norm(), 1.0);
  int root = f.vents.vents[0].pocket_id;
  while (f.forest.pockets[static_cast<std::size_t>(root)].parent >= 0) {
    root = f.forest.pockets[static_cast<std::size_t>(root)].parent;
  }
  const AirPocket& r = f.forest.pockets[static_cast<std::size_t>(root)];
  const double h0 = rough.thickness_mm;
  // The premise: when the pocket formed, the sheet over the dent was still flat at the top's rest height.
  const double birth_low = r.birth_positions_mm.col(2).minCoeff();
  const double birth_high = r.birth_positions_mm.col(2).maxCoeff();
  EXPECT_NEAR(birth_low, height + 0.5 * h0, 0.1);
  EXPECT_NEAR(birth_high, height + 0.5 * h0, 0.1);
  const double mid_sphere = (rim * rim + depth * depth) / (2 * depth) - 0.5 * h0;
  const double analytic = std::numbers::pi * depth * depth * (3 * mid_sphere - depth) / 3.0;
  const double tree = tree_volume_mm3(f.forest, root);
  std::printf(
      "rough dent: tree volume %.1f mm^3, analytic mid-surface cap %.1f mm^3 (dent's cap %.1f), "
      "sheet at birth z %.3f..%.3f\n",
      tree, analytic, cap_volume(rim, depth), birth_low, birth_high);
  EXPECT_NEAR(tree, analytic, 0.1 * analytic);
}

TEST(PocketDents, TwoDentsTwoVents)
{
  const Mold mold =
      make_block_with_dents(60, 40, 15, {Dent{-14.0, 0.0, 9.0, 3.0}, Dent{14.0, 0.0, 9.0, 3.0}});
  const Formed f = form(mold);
  ASSERT_EQ(f.vents.vents.size(), 2u);
  const double x0 = f.vents.vents[0].position_mm.x(), x1 = f.vents.vents[1].position_mm.x();
  EXPECT_NEAR(std::min(x0, x1), -14.0, 1.0);
  EXPECT_NEAR(std::max(x0, x1), 14.0, 1.0);
}

TEST(PocketDents, DentWithTwoSubDentsSplitsIntoTwoVents)
{
  const Mold mold = make_block_with_dents(
      60, 40, 15, {Dent{0.0, 0.0, 18.0, 2.0}, Dent{-8.0, 0.0, 5.0, 3.0}, Dent{8.0, 0.0, 5.0, 3.0}});
  const Formed f = form(mold);
  ASSERT_EQ(f.vents.vents.size(), 2u);
  const int a = f.vents.vents[0].pocket_id, b = f.vents.vents[1].pocket_id;
  const int parent = f.forest.pockets[a].parent;
  ASSERT_GE(parent, 0);
  EXPECT_EQ(f.forest.pockets[b].parent, parent) << "both sub-dents split off the wide dent's pocket";
  EXPECT_FALSE(f.forest.pockets[parent].closed);
}

// At the default 2 mm^2 sheet these molds leave discretization pockets of a
// few mm^3 (above 1 mm^3) but well under 1.5 h0 high; the gap bound drops them.
TEST(PocketDents, BumpFieldNeedsNoVent)
{
  const Mold mold = make_bump_field();
  const Formed f = form(mold);
  EXPECT_TRUE(f.vents.vents.empty());
}

TEST(PocketDents, ConeNeedsNoVent)
{
  const Mold mold = make_truncated_cone();
  const Formed f = form(mold);
  EXPECT_TRUE(f.vents.vents.empty());
}

// With the default loading step. The loading predictor used to drag the sheet
// enclosed by the stuck rim down with the clip onto the dent floor, so the
// dent attached at once and got no vent at all.
TEST(PocketDents, RoughMoldDentGetsItsVentWithTheDefaultLoadingStep)
{
  const double height = 6.0;
  const Mold mold = make_block_with_dents(40, 40, height, {Dent{0.0, 0.0, 10.0, 3.0}});
  MaterialProfile rough = material();
  rough.surface = MoldSurface::rough;
  const Formed f = form(mold, 2.0, rough, SimulationSettings{});
  ASSERT_EQ(f.vents.vents.size(), 1u);
  EXPECT_LT((f.vents.vents[0].position_mm - Eigen::Vector3d(0.0, 0.0, height - 3.0)).norm(), 1.0)
      << f.vents.vents[0].position_mm.transpose();
}

}  // namespace
}  // namespace thermoform::sim
