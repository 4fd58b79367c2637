#include "pockets/vents.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "pattern/previews.hpp"
#include "pockets/vented_model.hpp"
#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;
using testing::BruteForceMold;

// A forest of one kept leaf per (vertex, volume) pair, over `positions`.
AirPocketForest leaves(const Positions3& positions,
                       const std::vector<std::pair<int, double>>& vertex_and_volume)
{
  AirPocketForest forest;
  for (const auto& [vertex, volume] : vertex_and_volume) {
    AirPocket p;
    p.id = static_cast<int>(forest.pockets.size());
    p.volume_mm3 = volume;
    p.last_vertex = vertex;
    p.closing_point_mm = positions.row(vertex).transpose();
    forest.pockets.push_back(p);
  }
  merge_small_pockets(forest, 1.0);
  return forest;
}

double polygon_area(double radius, int segments)
{
  return 0.5 * segments * radius * radius * std::sin(2.0 * std::numbers::pi / segments);
}

TEST(VentPlacement, VentSitsOnTheMoldUnderTheClosingVertexInModelCoordinates)
{
  const Mold box = testing::box_mold(-20, 20, -20, 20, 20);
  const BruteForceMold target(box.vertices_mm, box.faces);
  Positions3 positions(3, 3);
  positions << 3.0, -4.0, 20.1,  // just above the top
      0.0, 0.0, 30.0,            // unused
      25.0, 0.0, 0.05;           // over the bed, outside the box
  AirPocketForest forest = leaves(positions, {{0, 50.0}, {2, 20.0}});
  Placement placement;
  placement.scale = 2.0;  // the model was in cm/2
  placement.offset_mm = Eigen::Vector3d(1.0, 2.0, 0.0);
  MachineProfile machine;
  const VentPlan plan = place_vents(forest, positions, target, machine, placement);
  ASSERT_EQ(plan.vents.size(), 1u);
  const Vent& v = plan.vents[0];
  EXPECT_EQ(v.pocket_id, 0);
  EXPECT_TRUE(v.position_mm.isApprox(Eigen::Vector3d(3.0, -4.0, 20.0), 1e-9));
  EXPECT_TRUE(v.normal.isApprox(Eigen::Vector3d::UnitZ(), 1e-9));
  EXPECT_TRUE(v.position_model.isApprox(Eigen::Vector3d(1.0, -3.0, 10.0), 1e-9));
  EXPECT_EQ(v.holes_needed, 1);
  ASSERT_EQ(plan.warnings.size(), 1u);
  EXPECT_NE(plan.warnings[0].find("closes on the bed"), std::string::npos) << plan.warnings[0];
}

TEST(VentPlacement, LargePocketsAskForMoreHolesAndPlateVentedOnesForNone)
{
  const Mold box = testing::box_mold(-20, 20, -20, 20, 20);
  const BruteForceMold target(box.vertices_mm, box.faces);
  Positions3 positions(2, 3);
  positions << 0.0, 0.0, 20.0, 5.0, 5.0, 20.0;
  AirPocketForest forest = leaves(positions, {{0, 250000.0}, {1, 30.0}});
  forest.pockets[1].plate_vented = true;
  MachineProfile machine;  // 100 cm^3/s
  const VentPlan plan = place_vents(forest, positions, target, machine, Placement{}, VentOptions{1.0});
  ASSERT_EQ(plan.vents.size(), 1u);
  EXPECT_EQ(plan.vents[0].holes_needed, 3);
  EXPECT_EQ(plan.plate_vented_pockets, 1);
  ASSERT_EQ(plan.warnings.size(), 1u);
  EXPECT_NE(plan.warnings[0].find("needs 3 holes"), std::string::npos) << plan.warnings[0];

  const fs::path path = fs::path(THERMOFORM_BINARY_DIR) / "vents_test.json";
  write_vents_json(path.string(), plan, machine);
  std::ifstream in(path);
  const auto doc = nlohmann::json::parse(in);
  ASSERT_EQ(doc.at("vents").size(), 1u);
  EXPECT_EQ(doc.at("vents")[0].at("holes_needed"), 3);
  EXPECT_DOUBLE_EQ(doc.at("vents")[0].at("position")[2].get<double>(), 20.0);
  EXPECT_EQ(doc.at("plate_vented_pockets"), 1);
}

TEST(VentedModel, ChannelsAreCutClosedManifoldAndOfTheRightVolume)
{
  Mold box = testing::box_mold(-20, 20, -20, 20, 20);
  box.placement.scale = 10.0;  // the input was in cm
  MachineProfile machine;
  std::vector<Vent> vents(2);
  vents[0].position_mm = Eigen::Vector3d(5.0, 5.0, 20.0);
  vents[1].position_mm = Eigen::Vector3d(-7.0, 3.0, 20.0);
  for (Vent& v : vents) {
    v.normal = Eigen::Vector3d::UnitZ();
  }
  const int segments = 24;
  const VentedModel vented = cut_vent_channels(box, vents, machine, segments);
  const MeshCheck check = check_mesh(vented.mold.vertices_mm, vented.mold.faces);
  EXPECT_TRUE(check.closed);
  EXPECT_TRUE(check.manifold);
  EXPECT_FALSE(check.self_intersecting);
  // Each vent: the narrow channel's 3 mm below the surface, the wide one from
  // 3 mm below the top to the bottom (17 mm of the box's 20).
  const double per_vent =
      polygon_area(machine.vent_opening_mm / 2, segments) * machine.vent_channel_depth_mm +
      polygon_area(machine.vent_channel_mm / 2, segments) * (20.0 - machine.vent_channel_depth_mm);
  const double expected = 40.0 * 40.0 * 20.0 - 2 * per_vent;
  EXPECT_NEAR(vented.model_volume_mm3, 32000.0, 1e-6);
  EXPECT_NEAR(vented.vented_volume_mm3, expected, 0.01 * 2 * per_vent);
  EXPECT_NEAR(check.volume, expected, 0.01 * 2 * per_vent);
  EXPECT_DOUBLE_EQ(vented.mold.placement.scale, 10.0);
}

TEST(VentedModel, TiltedVentOnAConeCutsCleanly)
{
  const Mold cone = testing::truncated_cone_mold(20, 8, 12, 48);
  MachineProfile machine;
  Vent v;
  // Halfway up the side, normal of the side face.
  const double r = 14.0, z = 6.0;
  v.position_mm = Eigen::Vector3d(r, 0, z);
  // The side rises 12 mm over 12 mm of radius: its outward normal is (1, 0, 1) / sqrt 2.
  v.normal = Eigen::Vector3d(1, 0, 1).normalized();
  const VentedModel vented = cut_vent_channels(cone, {v}, machine);
  const MeshCheck check = check_mesh(vented.mold.vertices_mm, vented.mold.faces);
  EXPECT_TRUE(check.closed);
  EXPECT_TRUE(check.manifold);
  EXPECT_FALSE(check.self_intersecting);
  EXPECT_LT(vented.vented_volume_mm3, vented.model_volume_mm3);
}

TEST(VentedModel, OpenModelIsAnInputError)
{
  Mold open = testing::box_mold(-20, 20, -20, 20, 20);
  open.faces.conservativeResize(10, 3);  // drop two faces
  open.source_path = "open.stl";
  try {
    (void)cut_vent_channels(open, {}, MachineProfile{});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("open.stl: cannot cut vents"), std::string::npos) << e.what();
  }
}

TEST(VentedModel, MeshCheckSeesHolesAndNonManifoldEdges)
{
  const Mold box = testing::box_mold(-1, 1, -1, 1, 1);
  EXPECT_TRUE(check_mesh(box.vertices_mm, box.faces).closed);
  EXPECT_NEAR(check_mesh(box.vertices_mm, box.faces).volume, 4.0, 1e-12);
  Triangles open = box.faces.topRows(11);
  EXPECT_FALSE(check_mesh(box.vertices_mm, open).closed);
  Triangles doubled(13, 3);
  doubled << box.faces, box.faces.row(0);
  EXPECT_FALSE(check_mesh(box.vertices_mm, doubled).manifold);
}

TEST(VentsPreview, DrawsAPicture)
{
  const Mold box = testing::box_mold(-20, 20, -20, 20, 20);
  const SheetMesh sheet = testing::grid_sheet(60, 30);
  VentPlan plan;
  plan.vents.resize(1);
  plan.vents[0].position_mm = Eigen::Vector3d(3, 4, 20);
  const fs::path path = fs::path(THERMOFORM_BINARY_DIR) / "vents_preview_test.png";
  write_vents_preview_png(path.string(), box, sheet, AirPocketForest{}, plan);
  EXPECT_GT(fs::file_size(path), 1000u);
}

}  // namespace
}  // namespace thermoform::sim
