// The same textured cone as glTF (metres, +Y up) and as OBJ (mm, +Z up) gives the same pattern: the red
// top and the blue wall land within a pixel of each other. Two plans, so slow.
#include <filesystem>

#include <gtest/gtest.h>

#include "pattern/texture.hpp"
#include "support/gltf_models.hpp"
#include "support/small_machine.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

bool is_red(const Eigen::Vector3d& c)
{
  return c.x() > 0.6 && c.z() < 0.4;
}
bool is_blue(const Eigen::Vector3d& c)
{
  return c.z() > 0.6 && c.x() < 0.4;
}

/// Centroid (pixels) and count of the pattern's pixels that `is`.
std::pair<Eigen::Vector2d, int> region(const Texture& pattern, bool (*is)(const Eigen::Vector3d&))
{
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int n = 0;
  for (int y = 0; y < pattern.height(); ++y) {
    for (int x = 0; x < pattern.width(); ++x) {
      if (is(pattern.texel(x, y))) {
        sum += Eigen::Vector2d(x, y);
        ++n;
      }
    }
  }
  return {n > 0 ? Eigen::Vector2d(sum / n) : sum, n};
}

TEST(PlanFormats, GlbAndObjOfTheSameModelGiveTheSamePattern)
{
  const test_meshes::TempDir dir;
  const fs::path config = testing::write_small_machine_config(dir);
  const Mold cone = testing::small_machine_cone();
  const fs::path glb = testing::write_textured_glb(cone, dir.path() / "cone.glb");
  const fs::path obj = testing::write_textured_obj(dir.path(), "cone", cone.vertices_mm, cone.faces);
  const testing::SmallPlan from_glb = testing::plan_on_small_machine(config, glb, dir.path() / "glb");
  const testing::SmallPlan from_obj = testing::plan_on_small_machine(config, obj, dir.path() / "obj");
  ASSERT_EQ(from_glb.exit_code, 0) << from_glb.output;
  ASSERT_EQ(from_obj.exit_code, 0) << from_obj.output;
  EXPECT_EQ(from_glb.summary["inputs"]["units"], "m");
  EXPECT_EQ(from_obj.summary["inputs"]["units"], "mm");
  const Texture a = load_texture((dir.path() / "glb" / "pattern.png").string());
  const Texture b = load_texture((dir.path() / "obj" / "pattern.png").string());
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  for (auto* is : {&is_red, &is_blue}) {
    const auto [a_centre, a_count] = region(a, is);
    const auto [b_centre, b_count] = region(b, is);
    EXPECT_GT(a_count, 20);
    EXPECT_LT((a_centre - b_centre).norm(), 1.0) << a_centre.transpose() << " vs " << b_centre.transpose();
    EXPECT_NEAR(b_count, a_count, 0.02 * a_count + 2);
  }
}

}  // namespace
}  // namespace thermoform::sim
