// The kit around the real meshes of ../shared/data/meshes, as loaded for the paper's former (no
// simulation: the kit needs only the placed model and its vents).
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "kit/kit.hpp"
#include "mesh/mold_loader.hpp"
#include "pockets/vented_model.hpp"
#include "support/mold_test_meshes.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

void check_kit(const char* file, MoldLoadOptions options, bool self_intersecting_input = false)
{
  const fs::path path = test_meshes::shared_meshes_dir() / file;
  SKIP_WITHOUT_SHARED_FILE(path);
  const MachineProfile machine;
  const Mold mold = load_mold(path, options, machine);
  const MeshCheck input = check_mesh(mold.vertices_mm, mold.faces);
  std::printf("[ input    ] %s: closed %d manifold %d self-intersecting %d volume %.1f\n", file, input.closed,
              input.manifold, input.self_intersecting, input.volume);
  if (self_intersecting_input) {
    // The closing extrusion of this relief crosses itself: no boolean can cut it (cut_vent_channels
    // refuses it too), so the kit says so in one line.
    EXPECT_TRUE(input.self_intersecting);
    try {
      (void)build_kit(mold, mold, {}, machine, path.string());
      ADD_FAILURE() << file << ": a kit around a self-intersecting model";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("not a closed surface without self-intersections"), std::string::npos)
          << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
    return;
  }
  const Kit kit = build_kit(mold, mold, {}, machine, path.string());
  for (const auto& [name, solid] : {std::pair{"plate", &kit.plate}, std::pair{"spacer", &kit.spacer}}) {
    const MeshCheck check = check_mesh(solid->vertices, solid->faces);
    EXPECT_TRUE(check.closed && check.manifold && !check.self_intersecting && check.volume > 0.0) << name;
  }
  const MeshCheck model = check_mesh(kit.model.vertices_mm, kit.model.faces);
  EXPECT_TRUE(model.closed && model.manifold && !model.self_intersecting && model.volume > 0.0) << file;
  // The spacer is inside exactly where the model's footprint is (0.1 mm from its outline excepted).
  const InsideTest spacer(kit.spacer);
  const Eigen::Vector2d lo = kit.footprint.region.vertices.colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = kit.footprint.region.vertices.colwise().maxCoeff().transpose();
  int compared = 0;
  for (double x = lo.x() - 2.0; x <= hi.x() + 2.0; x += 1.1) {
    for (double y = lo.y() - 2.0; y <= hi.y() + 2.0; y += 1.1) {
      if (distance_to_boundary(kit.footprint.region, {x, y}) < 0.1) {
        continue;
      }
      ++compared;
      EXPECT_EQ(spacer.inside({x, y, -1.0}), region_contains(kit.footprint.region, {x, y})) << x << ", " << y;
    }
  }
  EXPECT_GT(compared, 100);
  ASSERT_EQ(kit.summary.pins.size(), 2u);
  EXPECT_GE(kit.summary.pin_distance_mm, 0.6 * kit.summary.footprint_diameter_mm)
      << "footprint " << kit.summary.footprint_diameter_mm << " mm across";
  std::printf("[ kit      ] %s: footprint %.0f mm^2, %.1f mm across, pins %.1f mm apart (%.0f %%)\n", file,
              kit.summary.footprint_area_mm2, kit.summary.footprint_diameter_mm, kit.summary.pin_distance_mm,
              100.0 * kit.summary.pin_distance_mm / kit.summary.footprint_diameter_mm);
}

TEST(KitRealMeshes, Cone)
{
  check_kit("cone.stl", {});
}

TEST(KitRealMeshes, Cylinder)
{
  check_kit("cylinder.stl", {});
}

TEST(KitRealMeshes, Box)
{
  check_kit("box.stl", {});
}

TEST(KitRealMeshes, ThreePeaksClosedByASelfIntersectingExtrusionIsRefused)
{
  MoldLoadOptions o;
  o.fit_mm = 60.0;
  o.up = 'y';
  check_kit("three_peaks.off", o, true);
}

TEST(KitRealMeshes, Nefertiti)
{
  MoldLoadOptions o;
  o.fit_mm = 60.0;
  check_kit("nefertiti.off", o);
}

}  // namespace
}  // namespace thermoform::sim
