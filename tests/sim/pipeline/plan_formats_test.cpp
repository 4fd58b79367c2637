// A textured glTF model through `thermoform-sim plan` with no --units / --up: glTF's metres and +Y apply,
// and the pattern is red where the model's top is.
#include <filesystem>

#include <gtest/gtest.h>

#include "pattern/texture.hpp"
#include "support/gltf_models.hpp"
#include "support/small_machine.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

TEST(PlanFormats, TexturedGlbGivesARedPatternWhereTheTopIs)
{
  const test_meshes::TempDir dir;
  const fs::path config = testing::write_small_machine_config(dir);
  const Mold cone = testing::small_machine_cone();
  const fs::path glb = testing::write_textured_glb(cone, dir.path() / "cone.glb");
  const testing::SmallPlan plan = testing::plan_on_small_machine(config, glb, dir.path() / "out");
  ASSERT_EQ(plan.exit_code, 0) << plan.output;
  EXPECT_EQ(plan.summary["inputs"]["units"], "m") << "glTF's own unit, no --units given";
  EXPECT_EQ(plan.summary["inputs"]["up"], "y");
  EXPECT_NEAR(plan.summary["inputs"]["scale"].get<double>(), 1000.0, 1e-9);
  const Texture pattern = load_texture((dir.path() / "out" / "pattern.png").string());
  // The sheet's centre rests on the cone's top: red; the wall is blue.
  const Eigen::Vector3d centre = pattern.texel(pattern.width() / 2, pattern.height() / 2);
  EXPECT_GT(centre.x(), 0.6) << centre.transpose();
  EXPECT_LT(centre.z(), 0.4) << centre.transpose();
  int blue = 0;
  for (int y = 0; y < pattern.height(); ++y) {
    for (int x = 0; x < pattern.width(); ++x) {
      const Eigen::Vector3d c = pattern.texel(x, y);
      blue += c.z() > 0.6 && c.x() < 0.4 ? 1 : 0;
    }
  }
  EXPECT_GT(blue, 20) << "the wall is blue";
}

}  // namespace
}  // namespace thermoform::sim
