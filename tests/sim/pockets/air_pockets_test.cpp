#include "pockets/air_pockets.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

using testing::grid_sheet;
using testing::scripted_forming;

// A spherical-cap dent of rim radius `rim_mm` and depth `depth_mm` at (cx, cy).
double cap_depth(double x, double y, double cx, double cy, double rim_mm, double depth_mm)
{
  const double sphere_r = (rim_mm * rim_mm + depth_mm * depth_mm) / (2 * depth_mm);
  const double r2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
  if (r2 >= rim_mm * rim_mm) {
    return 0.0;
  }
  return std::sqrt(sphere_r * sphere_r - r2) - (sphere_r - depth_mm);
}

double cap_volume(double rim_mm, double depth_mm)
{
  return std::numbers::pi * depth_mm / 6.0 * (3 * rim_mm * rim_mm + depth_mm * depth_mm);
}

struct PocketRun {
  FormedSheet formed;
  AirPocketForest forest;
};

PocketRun run_forming(const SheetMesh& sheet, const std::function<double(double, double)>& depth,
                      double threshold_mm3 = 1.0)
{
  AirPocketTracker tracker(sheet);
  PocketRun r{scripted_forming(sheet, depth, 0.2, tracker), {}};
  r.forest = tracker.forest(r.formed.positions_mm);
  merge_small_pockets(r.forest, threshold_mm3);
  return r;
}

TEST(PocketTracking, OneDentIsOnePocketClosingAtItsDeepestPoint)
{
  const SheetMesh sheet = grid_sheet(60.0, 60);
  const PocketRun r =
      run_forming(sheet, [](double x, double y) { return cap_depth(x, y, 3.0, -2.0, 10.0, 3.0); });
  ASSERT_EQ(r.forest.raw_count(), 1);
  const AirPocket& p = r.forest.pockets[0];
  EXPECT_EQ(p.parent, -1);
  EXPECT_TRUE(p.children.empty());
  EXPECT_TRUE(p.closed);
  EXPECT_EQ(p.birth_step, 1);
  EXPECT_GT(p.death_step, p.birth_step);
  ASSERT_EQ(r.forest.vent_leaves(), std::vector<int>{0});
  const Eigen::Vector3d last = r.formed.positions_mm.row(p.vent_vertex).transpose();
  EXPECT_LT((last - Eigen::Vector3d(3.0, -2.0, -3.0)).norm(), 1.0);
  EXPECT_LT((p.vent_point_mm - Eigen::Vector3d(3.0, -2.0, -3.0)).norm(), 1.0);
  EXPECT_NEAR(p.volume_mm3, cap_volume(10.0, 3.0), 0.1 * cap_volume(10.0, 3.0));
}

TEST(PocketTracking, TwoDentsAreTwoRoots)
{
  const SheetMesh sheet = grid_sheet(60.0, 60);
  const PocketRun r = run_forming(sheet, [](double x, double y) {
    return cap_depth(x, y, -12.0, 0.0, 8.0, 2.0) + cap_depth(x, y, 12.0, 0.0, 8.0, 3.0);
  });
  ASSERT_EQ(r.forest.raw_count(), 2);
  EXPECT_EQ(r.forest.pockets[0].parent, -1);
  EXPECT_EQ(r.forest.pockets[1].parent, -1);
  EXPECT_EQ(r.forest.vent_leaves().size(), 2u);
}

TEST(PocketTracking, DentWithTwoSubDentsSplits)
{
  const SheetMesh sheet = grid_sheet(60.0, 60);
  auto depth = [](double x, double y) {
    return cap_depth(x, y, 0.0, 0.0, 22.0, 2.0) + cap_depth(x, y, -9.0, 0.0, 6.0, 3.0) +
           cap_depth(x, y, 9.0, 0.0, 6.0, 3.0);
  };
  const PocketRun r = run_forming(sheet, depth);
  // The grid also leaves a sliver of the big dent's flat bottom as a tiny pocket; merging removes it.
  ASSERT_GE(r.forest.raw_count(), 3);
  const AirPocket& root = r.forest.pockets[0];
  EXPECT_EQ(root.parent, -1);
  EXPECT_FALSE(root.closed);
  EXPECT_EQ(std::count_if(root.children.begin(), root.children.end(),
                          [&](int c) { return r.forest.pockets[c].kept; }),
            2);
  const auto leaves = r.forest.vent_leaves();
  ASSERT_EQ(leaves.size(), 2u);
  // The deepest point of each sub-dent, shifted towards the centre by the big dent's slope.
  double deepest_x = 0.0;
  for (double x = 0.0; x < 15.0; x += 0.01) {
    deepest_x = depth(x, 0.0) > depth(deepest_x, 0.0) ? x : deepest_x;
  }
  for (int leaf : leaves) {
    EXPECT_EQ(r.forest.pockets[leaf].parent, 0);
    const Eigen::Vector3d at = r.formed.positions_mm.row(r.forest.pockets[leaf].vent_vertex).transpose();
    EXPECT_LT(Eigen::Vector2d(std::abs(at.x()) - deepest_x, at.y()).norm(), 1.0);
  }
  // The forest accounts for all the air: the tree's volume is that of the whole relief.
  double total = 0.0;
  for (const AirPocket& p : r.forest.pockets) {
    total += p.volume_mm3;
  }
  EXPECT_GT(total, cap_volume(22.0, 2.0));
  EXPECT_LT(total, cap_volume(22.0, 2.0) + 2 * cap_volume(6.0, 3.0));
}

TEST(PocketTracking, SmallBumpsMergeAwayAndTreesBelowThresholdDrop)
{
  const SheetMesh sheet = grid_sheet(40.0, 80);
  // A field of tiny dents between bumps, each far below 1 mm^3.
  auto depth = [](double x, double y) {
    double d = 0.0;
    for (int i = -2; i <= 2; ++i) {
      for (int j = -2; j <= 2; ++j) {
        d += cap_depth(x, y, 6.0 * i, 6.0 * j, 1.5, 0.2);
      }
    }
    return d;
  };
  AirPocketTracker tracker(sheet);
  const FormedSheet formed = scripted_forming(sheet, depth, 0.05, tracker);
  AirPocketForest forest = tracker.forest(formed.positions_mm);
  EXPECT_EQ(forest.raw_count(), 25);
  merge_small_pockets(forest, 1.0);
  EXPECT_TRUE(forest.vent_leaves().empty());
  EXPECT_EQ(forest.kept_count(), 0);
  for (const AirPocket& p : forest.pockets) {
    EXPECT_TRUE(p.dropped);
    EXPECT_LT(p.volume_mm3, 1.0);
  }
  merge_small_pockets(forest, 0.0);
  EXPECT_EQ(forest.vent_leaves().size(), 25u);
}

AirPocketForest hand_forest(const std::vector<std::pair<int, double>>& parent_and_volume)
{
  AirPocketForest forest;
  for (std::size_t i = 0; i < parent_and_volume.size(); ++i) {
    AirPocket p;
    p.id = static_cast<int>(i);
    p.parent = parent_and_volume[i].first;
    p.volume_mm3 = parent_and_volume[i].second;
    p.last_vertex = 100 + p.id;
    if (p.parent >= 0) {
      forest.pockets[p.parent].children.push_back(p.id);
    }
    forest.pockets.push_back(p);
  }
  return forest;
}

TEST(PocketMerging, SmallBranchesMergeIntoSplitParentsAndSmallTreesDrop)
{
  AirPocketForest forest = hand_forest({
      {-1, 5.0},  // 0: root
      {0, 10.0},  // 1: big leaf, kept
      {0, 0.5},   // 2: small leaf, merged into 0
      {0, 0.3},   // 3: small split whose branches 4, 5 merge into it, then it into 0
      {3, 0.2},   // 4
      {3, 0.1},   // 5
      {-1, 0.2},  // 6: a tree of 0.5 in all: dropped
      {6, 0.3},   // 7
      {-1, 0.5},  // 8: a tree of 1.2 whose branches all merge: vented where its larger branch closed
      {8, 0.3},   // 9
      {8, 0.4},   // 10
  });
  merge_small_pockets(forest, 1.0);
  EXPECT_TRUE(forest.pockets[0].kept);
  EXPECT_TRUE(forest.pockets[1].kept);
  for (int merged : {2, 3, 4, 5, 9, 10}) {
    EXPECT_FALSE(forest.pockets[merged].kept) << merged;
    EXPECT_FALSE(forest.pockets[merged].dropped) << merged;
  }
  EXPECT_NEAR(forest.pockets[3].merged_volume_mm3, 0.6, 1e-12);
  EXPECT_NEAR(forest.pockets[0].merged_volume_mm3, 6.1, 1e-12);
  EXPECT_TRUE(forest.pockets[6].dropped);
  EXPECT_TRUE(forest.pockets[7].dropped);
  EXPECT_TRUE(forest.pockets[8].kept);
  EXPECT_NEAR(forest.pockets[8].merged_volume_mm3, 1.2, 1e-12);
  EXPECT_EQ(forest.pockets[8].vent_vertex, 110);
  EXPECT_EQ(forest.vent_leaves(), (std::vector<int>{1, 8}));
  EXPECT_EQ(forest.kept_count(), 3);
}

TEST(PocketTracking, FlatMoldHasNoPocketAndLoadingIsIgnored)
{
  const SheetMesh sheet = grid_sheet(30.0, 30);
  const PocketRun r = run_forming(sheet, [](double, double) { return 0.0; });
  EXPECT_EQ(r.forest.raw_count(), 0);
}

TEST(PocketTracking, RegionVolumeOfAPrismIsExact)
{
  // One triangle lifted by 2 mm above a copy of itself; the boundary is the
  // triangle's rim, so this is a degenerate "closed" surface only at the rim:
  // use a square of two triangles whose outer vertices stay put and whose centre rises.
  const SheetMesh sheet = grid_sheet(2.0, 2);  // 9 vertices, the centre is vertex 4
  Positions3 a(9, 3), b(9, 3);
  a.leftCols<2>() = sheet.rest_mm;
  a.col(2).setZero();
  b = a;
  b(4, 2) = -3.0;
  std::vector<int> all(8);
  for (int t = 0; t < 8; ++t) {
    all[t] = t;
  }
  // The hat function of the centre: its support (6 of the 8 triangles, area 3) times height 3, over 3.
  EXPECT_NEAR(region_volume_mm3(sheet.triangles, all, a, b), 3.0 * 3.0 / 3.0, 1e-12);
}

// Answers "bed" for the plate-hole probes (just above z = 0) when `holes_open`,
// and for points with x > bed_beyond_x_mm; "mold" everywhere else.
class ProbeTarget : public CollisionTarget {
 public:
  ProbeTarget(bool holes_open, double bed_beyond_x_mm)
      : holes_open_(holes_open), bed_beyond_x_mm_(bed_beyond_x_mm)
  {
  }
  SurfaceSample nearest(const Eigen::Vector3d& p) const override
  {
    const bool probe = std::abs(p.z() - 0.05) < 1e-9;
    const bool bed = (probe && holes_open_) || p.x() > bed_beyond_x_mm_;
    SurfaceSample s;
    s.signed_distance_mm = bed ? 0.05 : -1.0;
    s.mold_face = bed ? -1 : 0;
    return s;
  }

 private:
  bool holes_open_;
  double bed_beyond_x_mm_;
};

TEST(PocketTracking, PlateHoleUnderThePocketVentsIt)
{
  const SheetMesh sheet = grid_sheet(60.0, 60);
  // A dent over the hole at (10, 10) of a 10 mm grid.
  PocketRun r = run_forming(sheet, [](double x, double y) { return cap_depth(x, y, 12.0, 12.0, 6.0, 2.0); });
  ASSERT_EQ(r.forest.raw_count(), 1);
  auto mark = [&](double pitch, const ProbeTarget& target) {
    r.forest.pockets[0].plate_vented = false;
    mark_plate_vented(r.forest, sheet.triangles, r.formed.positions_mm, pitch, 110.0, 110.0, target);
    return r.forest.pockets[0].plate_vented;
  };
  constexpr double kNowhere = 1e9;
  EXPECT_TRUE(mark(10.0, ProbeTarget(true, kNowhere)));
  EXPECT_FALSE(mark(10.0, ProbeTarget(false, kNowhere))) << "a hole covered by the mold vents nothing";
  EXPECT_FALSE(mark(30.0, ProbeTarget(true, kNowhere))) << "no hole of a 30 mm grid lies under the dent";
  // A floor that reaches the bed (the region spans x = 6 .. 18) vents through the plate.
  EXPECT_TRUE(mark(30.0, ProbeTarget(false, 16.0)));
  EXPECT_FALSE(mark(30.0, ProbeTarget(false, 19.0)));
}

TEST(PocketMerging, SliversBelowTheGapBoundCountAsSmallWhateverTheirVolume)
{
  AirPocketForest forest = hand_forest({
      {-1, 5.0},  // 0: a sliver root of 5 mm^3 standing 0.8 mm high: dropped
      {-1, 5.0},  // 1: root of a dent whose air stands 1.2 mm ...
      {1, 4.0},   // 2: ... one branch a sliver (merged into 1) ...
      {1, 6.0},   // 3: ... the other deep (kept, vented)
      {-1, 2.0},  // 4: a shallow root whose late-born child stands high: the tree counts
      {4, 2.0},   // 5
  });
  const double gap[] = {0.8, 1.2, 0.9, 3.0, 1.0, 2.0};
  for (AirPocket& p : forest.pockets) {
    p.birth_gap_mm = gap[p.id];
  }
  merge_small_pockets(forest, 1.0, sliver_gap_mm(1.0));
  EXPECT_TRUE(forest.pockets[0].dropped);
  EXPECT_TRUE(forest.pockets[1].kept);
  EXPECT_FALSE(forest.pockets[2].kept);
  EXPECT_FALSE(forest.pockets[2].dropped);
  EXPECT_TRUE(forest.pockets[3].kept);
  EXPECT_NEAR(forest.pockets[1].merged_volume_mm3, 9.0, 1e-12);
  EXPECT_NEAR(forest.pockets[1].subtree_gap_mm, 3.0, 1e-12);
  EXPECT_TRUE(forest.pockets[5].kept);
  EXPECT_NEAR(forest.pockets[4].subtree_gap_mm, 2.0, 1e-12);
  EXPECT_EQ(forest.vent_leaves(), (std::vector<int>{3, 5}));
  // Without the gap bound every one of these is above 1 mm^3.
  merge_small_pockets(forest, 1.0);
  EXPECT_TRUE(forest.pockets[0].kept);
  EXPECT_TRUE(forest.pockets[2].kept);
  EXPECT_THROW(merge_small_pockets(forest, 1.0, -0.1), InputError);
}

TEST(PocketTracking, NegativeThresholdIsAnInputError)
{
  AirPocketForest forest;
  EXPECT_THROW(merge_small_pockets(forest, -1.0), InputError);
}

TEST(PocketTracking, JsonListsTheForest)
{
  const SheetMesh sheet = grid_sheet(60.0, 60);
  const PocketRun r = run_forming(sheet, [](double x, double y) {
    return cap_depth(x, y, 0.0, 0.0, 22.0, 2.0) + cap_depth(x, y, -9.0, 0.0, 6.0, 3.0) +
           cap_depth(x, y, 9.0, 0.0, 6.0, 3.0);
  });
  const auto path = std::filesystem::path(THERMOFORM_BINARY_DIR) / "air_pockets_test.json";
  write_air_pockets_json(path.string(), r.forest, 1.0);
  std::ifstream in(path);
  const auto doc = nlohmann::json::parse(in);
  ASSERT_EQ(doc.at("pockets").size(), static_cast<std::size_t>(r.forest.raw_count()));
  EXPECT_EQ(doc.at("pockets")[0].at("kind"), "split");
  EXPECT_TRUE(doc.at("pockets")[0].at("parent").is_null());
  EXPECT_EQ(doc.at("pockets")[1].at("parent"), 0);
  EXPECT_EQ(doc.at("pockets")[1].at("state"), "kept");
  EXPECT_EQ(doc.at("vent_leaves").size(), 2u);
  EXPECT_EQ(doc.at("raw_count"), r.forest.raw_count());
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));
}

}  // namespace
}  // namespace thermoform::sim
