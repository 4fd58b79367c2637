// The fabrication kit (docs/kit.md): every part a closed solid, the spacer's footprint the model's,
// the pins on the plate's hole centres, every vent open down into a plate hole, bad input one line.
#include "kit/kit.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "pockets/vented_model.hpp"
#include "support/mold_test_meshes.hpp"
#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

void expect_closed_solid(const Solid& solid, const char* what)
{
  const MeshCheck check = check_mesh(solid.vertices, solid.faces);
  EXPECT_TRUE(check.closed) << what;
  EXPECT_TRUE(check.manifold) << what << " (manifold and consistently oriented)";
  EXPECT_FALSE(check.self_intersecting) << what;
  EXPECT_GT(check.volume, 0.0) << what << " (outward: positive volume)";
}

Vent vent_at(double x, double y, double z, int pocket)
{
  Vent v;
  v.pocket_id = pocket;
  v.position_mm = Eigen::Vector3d(x, y, z);
  v.normal = Eigen::Vector3d::UnitZ();
  return v;
}

std::string kit_error(const Mold& mold, const MachineProfile& machine)
{
  try {
    (void)build_kit(mold, mold, {}, machine, "model.stl");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

Mold tube_mold(double outer, double inner, double height)
{
  const Polygon2 out = {{-outer, -outer}, {outer, -outer}, {outer, outer}, {-outer, outer}};
  const Polygon2 in = {{-inner, -inner}, {-inner, inner}, {inner, inner}, {inner, -inner}};
  const Solid s = extrude(triangulate_with_holes(out, {in}), 0.0, height);
  Mold mold;
  mold.vertices_mm = s.vertices;
  mold.faces = s.faces;
  return mold;
}

TEST(KitPlate, IsAClosedSolidThatFitsTheContainerWithTheClearance)
{
  const MachineProfile machine;
  const Solid plate = make_kit_plate(machine);
  expect_closed_solid(plate, "plate");
  const Eigen::Vector3d lo = plate.vertices.colwise().minCoeff().transpose();
  const Eigen::Vector3d hi = plate.vertices.colwise().maxCoeff().transpose();
  EXPECT_NEAR(hi.x() - lo.x(), machine.kit.container_x_mm - machine.kit.fit_clearance_mm, 1e-9);
  EXPECT_NEAR(hi.y() - lo.y(), machine.kit.container_y_mm - machine.kit.fit_clearance_mm, 1e-9);
  EXPECT_NEAR(hi.z(), -machine.kit.spacer_height_mm, 1e-12);
  EXPECT_NEAR(hi.z() - lo.z(), machine.kit.plate_thickness_mm, 1e-12);
  // It carries the largest footprint the working area allows.
  EXPECT_GE(hi.x() - lo.x(), machine.working_area_x_mm);
  EXPECT_GE(hi.y() - lo.y(), machine.working_area_y_mm);
  const std::vector<PlateHole> holes = plate_holes(machine);
  EXPECT_EQ(holes.size(), 121u);
  const InsideTest inside(plate);
  const double mid = hi.z() - machine.kit.plate_thickness_mm / 2.0;
  for (const PlateHole& hole : holes) {
    EXPECT_FALSE(inside.inside({hole.centre_mm.x(), hole.centre_mm.y(), mid})) << hole.i << "," << hole.j;
    // The hole is at least its nominal diameter wide (its polygon is circumscribed).
    const double r = machine.plate_hole_diameter_mm / 2.0 - 1e-3;
    for (int k = 0; k < 16; ++k) {
      const double a = 2.0 * std::numbers::pi * k / 16;
      EXPECT_FALSE(
          inside.inside({hole.centre_mm.x() + r * std::cos(a), hole.centre_mm.y() + r * std::sin(a), mid}));
    }
    EXPECT_TRUE(inside.inside({hole.centre_mm.x() + 5.0, hole.centre_mm.y() + 5.0, mid}));
  }
  const double hole_area =
      24 * std::pow(machine.plate_hole_diameter_mm / 2.0, 2) * std::tan(std::numbers::pi / 24);
  // The corner cut at +x +y (5 mm legs) marks the plate's orientation.
  const double volume =
      ((hi.x() - lo.x()) * (hi.y() - lo.y()) - 12.5 - 121 * hole_area) * machine.kit.plate_thickness_mm;
  EXPECT_FALSE(inside.inside({hi.x() - 1.0, hi.y() - 1.0, mid}));
  EXPECT_TRUE(inside.inside({lo.x() + 1.0, hi.y() - 1.0, mid}));
  EXPECT_NEAR(check_mesh(plate.vertices, plate.faces).volume, volume, 1e-6 * volume);
}

TEST(KitPlate, KitPlateStlIsWritten)
{
  const test_meshes::TempDir dir;
  write_kit_plate_stl(MachineProfile{}, dir.path() / "plate.stl");
  EXPECT_GT(fs::file_size(dir.path() / "plate.stl"), 84u);
}

struct BoxKit : ::testing::Test {
  MachineProfile machine;
  Mold box = testing::box_mold(-30, 30, -20, 20, 20);
  std::vector<Vent> vents = {vent_at(5.3, 4.1, 20, 0), vent_at(-12.5, -6.5, 20, 1),
                             vent_at(10.2, -9.8, 20, 2)};
  Kit kit;
  void SetUp() override
  {
    box.placement.scale = 10.0;  // the input was in cm
    box.placement.offset_mm = Eigen::Vector3d(0.0, 0.0, 0.0);
    const VentedModel vented = cut_vent_channels(box, vents, machine);
    kit = build_kit(box, vented.mold, vents, machine, "box.stl");
  }
};

TEST_F(BoxKit, EveryPartIsAClosedSolid)
{
  expect_closed_solid(kit.plate, "plate");
  expect_closed_solid(kit.spacer, "spacer");
  expect_closed_solid(solid_of(kit.model), "model");
  EXPECT_TRUE(kit.summary.written);
  EXPECT_TRUE(kit.summary.footprint_flat);
}

TEST_F(BoxKit, TheSpacersFootprintIsTheModels)
{
  const Footprint model = model_footprint(box, "box");
  EXPECT_NEAR(model.area_mm2, 60.0 * 40.0, 1e-9);
  const InsideTest spacer(kit.spacer);
  int compared = 0;
  for (double x = -35.0; x <= 35.0; x += 0.7) {
    for (double y = -25.0; y <= 25.0; y += 0.7) {
      const Eigen::Vector2d p(x, y);
      bool near_channel = false;
      for (const KitVentDrain& d : kit.summary.drains) {
        near_channel = near_channel || (p - d.exit_mm).norm() < machine.vent_channel_mm;
      }
      if (near_channel || distance_to_boundary(model.region, p) < 0.1) {
        continue;
      }
      ++compared;
      EXPECT_EQ(spacer.inside({x, y, -1.0}), region_contains(model.region, p)) << x << ", " << y;
    }
  }
  EXPECT_GT(compared, 5000);
}

TEST_F(BoxKit, PinsSitOnPlateHoleCentresFarApartWithTheClearance)
{
  const KitSummary& s = kit.summary;
  ASSERT_EQ(s.pins.size(), 2u);
  EXPECT_NEAR(s.plate_hole_diameter_mm - s.pin_diameter_mm, machine.kit.fit_clearance_mm, 1e-12);
  EXPECT_NEAR(s.model_hole_diameter_mm - s.pin_diameter_mm, machine.kit.fit_clearance_mm, 1e-12);
  const double spacer = machine.kit.spacer_height_mm;
  const double pitch = machine.plate_hole_pitch_mm;
  for (const KitPin& pin : s.pins) {
    EXPECT_NEAR(pin.machine_mm.x(), pin.hole_i * pitch, 1e-12);
    EXPECT_NEAR(pin.machine_mm.y(), pin.hole_j * pitch, 1e-12);
    // The down pin's tip, measured on the mesh: its vertices' centre and radius.
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    double r_max = 0.0;
    int n = 0;
    for (Eigen::Index v = 0; v < kit.spacer.vertices.rows(); ++v) {
      const Eigen::Vector2d q = kit.spacer.vertices.row(v).head<2>().transpose();
      if (std::abs(kit.spacer.vertices(v, 2) - (-spacer - machine.kit.pin_length_mm)) < 1e-9 &&
          (q - pin.machine_mm.head<2>()).norm() < 2.0) {
        sum += q;
        r_max = std::max(r_max, (q - pin.machine_mm.head<2>()).norm());
        ++n;
      }
    }
    ASSERT_EQ(n, 25) << "a 24-gon tip and its centre";
    EXPECT_LT((sum / n - Eigen::Vector2d(pin.hole_i * pitch, pin.hole_j * pitch)).norm(), 0.05);
    EXPECT_LE(r_max, s.pin_diameter_mm / 2.0 + 1e-9);
    // Pin in the spacer, hole in the model, at the same place.
    const InsideTest spacer_solid(kit.spacer);
    const InsideTest model_solid(solid_of(kit.model));
    const double up = machine.kit.pin_length_mm / 2.0;
    EXPECT_TRUE(spacer_solid.inside({pin.machine_mm.x(), pin.machine_mm.y(), up}));
    EXPECT_FALSE(model_solid.inside({pin.machine_mm.x(), pin.machine_mm.y(), up}));
    EXPECT_FALSE(model_solid.inside(
        {pin.machine_mm.x() + s.model_hole_diameter_mm / 2.0 - 0.02, pin.machine_mm.y(), up}));
    EXPECT_TRUE(model_solid.inside({pin.machine_mm.x() + 3.0, pin.machine_mm.y(), up}));
    EXPECT_TRUE(spacer_solid.inside({pin.machine_mm.x(), pin.machine_mm.y(), -spacer - 1.0}));
    // The model's own coordinates (cm here).
    EXPECT_LT((box.placement.to_machine(pin.model) - pin.machine_mm).norm(), 1e-9);
  }
  EXPECT_GE(s.pin_distance_mm, 0.6 * s.footprint_diameter_mm);
  EXPECT_NEAR(s.pin_distance_mm, (s.pins[0].machine_mm - s.pins[1].machine_mm).norm(), 1e-12);
}

TEST_F(BoxKit, EveryVentIsOpenFromItsOpeningIntoAPlateHole)
{
  const InsideTest plate(kit.plate);
  const InsideTest spacer(kit.spacer);
  const InsideTest model(solid_of(kit.model));
  ASSERT_EQ(kit.vent_paths.size(), vents.size());
  const double plate_bottom = -machine.kit.spacer_height_mm - machine.kit.plate_thickness_mm;
  std::set<std::string> routes;
  for (std::size_t k = 0; k < kit.vent_paths.size(); ++k) {
    const VentPath& path = kit.vent_paths[k];
    const KitVentDrain& drain = kit.summary.drains[k];
    routes.insert(drain.route);
    ASSERT_TRUE(drain.route == "groove" || drain.route == "over_hole") << drain.route;
    ASSERT_GE(path.points.size(), 4u);
    EXPECT_LT(path.points.back().z(), plate_bottom);
    const Eigen::Vector2d hole(drain.hole_i * machine.plate_hole_pitch_mm,
                               drain.hole_j * machine.plate_hole_pitch_mm);
    EXPECT_LT((path.points.back().head<2>() - hole).norm(), 1e-9);
    int steps = 0;
    for (std::size_t i = 0; i + 1 < path.points.size(); ++i) {
      const Eigen::Vector3d a = path.points[i];
      const Eigen::Vector3d b = path.points[i + 1];
      const int n = std::max(1, static_cast<int>((b - a).norm() / 0.05));
      for (int s = 0; s <= n; ++s) {
        const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(s) / n);
        ++steps;
        EXPECT_FALSE(model.inside(p))
            << "pocket " << path.pocket_id << " blocked by the model at " << p.transpose();
        EXPECT_FALSE(spacer.inside(p))
            << "pocket " << path.pocket_id << " blocked by the spacer at " << p.transpose();
        EXPECT_FALSE(plate.inside(p))
            << "pocket " << path.pocket_id << " blocked by the plate at " << p.transpose();
      }
    }
    EXPECT_GT(steps, 100);
  }
  EXPECT_TRUE(routes.contains("groove"));
  EXPECT_TRUE(routes.contains("over_hole")) << "the vent at (10.2, -9.8) sits over the hole at (10, -10)";
}

TEST_F(BoxKit, AssembledTheModelIsWhereTheSimulationHadIt)
{
  const test_meshes::TempDir dir;
  write_kit_files(dir.path() / "kit", kit, machine, "box.stl");
  for (const char* name : {"plate.stl", "spacer.stl", "kit.3mf", "assembly.png"}) {
    EXPECT_GT(fs::file_size(dir.path() / "kit" / name), 100u) << name;
  }
  const auto parts = read_kit_3mf(dir.path() / "kit" / "kit.3mf");
  ASSERT_EQ(parts.size(), 3u);
  EXPECT_EQ(parts[0].first, "plate");
  EXPECT_EQ(parts[1].first, "spacer");
  EXPECT_EQ(parts[2].first, "model");
  const Eigen::Vector3d shift = -kit.plate.vertices.colwise().minCoeff().transpose();
  EXPECT_NEAR(parts[0].second.vertices.col(2).minCoeff(), 0.0, 1e-5)
      << "the assembly stands on the printer's bed";
  const Solid& model = parts[2].second;
  // Every vertex of the simulated mold is a vertex of the assembled model, within 0.1 mm.
  for (Eigen::Index v = 0; v < box.vertices_mm.rows(); ++v) {
    const Eigen::RowVector3d p = box.vertices_mm.row(v) + shift.transpose();
    const double d = (model.vertices.rowwise() - p).rowwise().norm().minCoeff();
    EXPECT_LT(d, 0.1) << "vertex " << v;
  }
  for (const auto& [name, solid] : parts) {
    expect_closed_solid(solid, name.c_str());
  }
  // A PNG: its signature, then the IHDR chunk with the width and height (big-endian).
  std::ifstream png(dir.path() / "kit" / "assembly.png", std::ios::binary);
  unsigned char head[24] = {};
  png.read(reinterpret_cast<char*>(head), sizeof head);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(head + 1), 3), "PNG");
  auto be32 = [&](int at) {
    return (head[at] << 24) | (head[at + 1] << 16) | (head[at + 2] << 8) | head[at + 3];
  };
  EXPECT_GT(be32(16), 400);
  EXPECT_GT(be32(20), 300);
}

TEST(KitFootprint, HolesInTheFootprintStayHoles)
{
  const MachineProfile machine;
  const Mold tube = tube_mold(25.0, 8.0, 15.0);
  const Footprint fp = model_footprint(tube, "tube");
  EXPECT_NEAR(fp.area_mm2, 50.0 * 50.0 - 16.0 * 16.0, 1e-6);
  EXPECT_FALSE(region_contains(fp.region, {0.0, 0.0}));
  const Kit kit = build_kit(tube, tube, {}, machine, "tube");
  expect_closed_solid(kit.spacer, "spacer");
  const InsideTest spacer(kit.spacer);
  EXPECT_FALSE(spacer.inside({0.0, 0.0, -1.0}));
  EXPECT_TRUE(spacer.inside({16.0, 3.0, -1.0}));
  EXPECT_GE(kit.summary.pin_distance_mm, 0.6 * kit.summary.footprint_diameter_mm);
}

TEST(KitBadInput, TooSmallAFootprintIsRefusedInOneLine)
{
  const std::string e = kit_error(testing::box_mold(-3, 3, -3, 3, 10), MachineProfile{});
  EXPECT_NE(e.find("model.stl: the footprint"), std::string::npos) << e;
  EXPECT_NE(e.find("too small for two pins: 1 plate hole centre(s)"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
}

TEST(KitBadInput, AFootprintLargerThanTheContainerIsRefused)
{
  MachineProfile machine;
  machine.kit.container_x_mm = 50.0;
  const std::string e = kit_error(testing::box_mold(-30, 30, -20, 20, 20), machine);
  EXPECT_NE(e.find("is larger than the container's plate (49.8 x 119.8 mm)"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
}

TEST(KitBadInput, AModelAboveTheBedIsRefused)
{
  Mold lifted = testing::box_mold(-30, 30, -20, 20, 20);
  lifted.vertices_mm.col(2).array() += 2.0;
  const std::string e = kit_error(lifted, MachineProfile{});
  EXPECT_EQ(e,
            "model.stl: the model does not reach the bed (its lowest point is at z = 2.00 mm); the spacer's "
            "top is z = 0");
}

TEST(KitBadInput, ABottomThatIsNotFlatIsExtrudedFromTheLowestOutline)
{
  // A box standing on one edge of its bottom (tilted 20 degrees about x): nothing flat on the bed.
  Mold tilted = testing::box_mold(-30, 30, -20, 20, 20);
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(20.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (Eigen::Index v = 0; v < tilted.vertices_mm.rows(); ++v) {
    tilted.vertices_mm.row(v) = (turn * tilted.vertices_mm.row(v).transpose()).transpose();
  }
  tilted.vertices_mm.col(2).array() -= tilted.vertices_mm.col(2).minCoeff();
  const Footprint fp = model_footprint(tilted, "tilted.stl");
  EXPECT_FALSE(fp.flat);
  EXPECT_NE(fp.note.find("tilted.stl: the bottom is not flat"), std::string::npos) << fp.note;
  EXPECT_GT(fp.area_mm2, 0.0);
  // Either a kit with the note among its warnings or a one-line refusal; never a crash.
  try {
    const Kit kit = build_kit(tilted, tilted, {}, MachineProfile{}, "tilted.stl");
    EXPECT_FALSE(kit.summary.footprint_flat);
    EXPECT_FALSE(kit.warnings.empty());
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
}

TEST(KitProfile, AbsentKitObjectMeansThePapersFormerAndBadValuesNameTheField)
{
  nlohmann::json machine;
  {
    std::ifstream in(fs::path(THERMOFORM_SOURCE_DIR) / "config" / "machines" / "paper-former.json");
    machine = nlohmann::json::parse(in);
  }
  const MachineProfile defaults = parse_machine_profile(machine.dump(), "machine.json");
  EXPECT_EQ(defaults.kit.spacer_height_mm, 5.0);
  EXPECT_EQ(defaults.kit.fit_clearance_mm, 0.2);
  EXPECT_NEAR(kit_pin_diameter_mm(defaults), 1.8, 1e-12);
  const nlohmann::json kit = {{"container_x_mm", 120.0},   {"container_y_mm", 120.0},
                              {"plate_thickness_mm", 4.0}, {"pin_length_mm", 3.0},
                              {"fit_clearance_mm", 0.2},   {"spacer_height_mm", 5.0}};
  machine["kit"] = kit;
  EXPECT_EQ(parse_machine_profile(machine.dump(), "machine.json").content_hash.size(), 16u);
  auto error = [&](const char* key, const nlohmann::json& value) {
    nlohmann::json document = machine;
    if (value.is_null()) {
      document["kit"].erase(key);
    } else {
      document["kit"][key] = value;
    }
    try {
      (void)parse_machine_profile(document.dump(), "machine.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error("pin_length_mm", 5.0),
            "machine.json: kit.pin_length_mm: must be > 0 and <= plate_thickness_mm, got 5");
  EXPECT_EQ(error("fit_clearance_mm", 1.5),
            "machine.json: kit.fit_clearance_mm: must be > 0 and < plate_hole_diameter_mm / 2, got 1.5");
  EXPECT_EQ(error("container_x_mm", 100.0),
            "machine.json: kit.container_x_mm: must hold the plate's hole grid and the clearance (>= 104.2), "
            "got 100");
  EXPECT_EQ(error("spacer_height_mm", 3.0),
            "machine.json: kit.spacer_height_mm: must be >= vent_channel_mm + 1, got 3");
  EXPECT_NE(error("spacer_height_mm", nullptr).find("kit.spacer_height_mm"), std::string::npos);
  EXPECT_EQ(error("pin_diameter_mm", 1.8), "machine.json: kit.pin_diameter_mm: unknown key");
}

}  // namespace
}  // namespace thermoform::sim
