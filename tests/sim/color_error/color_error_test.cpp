#include "color_error/color_error.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>

#include <gtest/gtest.h>

#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

TEST(ColorError, ShownColourIsTheDensityDilutedByStretch)
{
  const Eigen::Vector3d blue(0.2, 0.4, 0.8);
  EXPECT_LT((shown_rgb(blue, 1.0, false, 8) - blue).norm(), 1e-12) << "no stretch, no change";
  EXPECT_LT((shown_rgb(blue, 2.0, true, 8) - blue).norm(), 1e-12) << "compensation makes up for A'/A = 2";
  const Eigen::Vector3d diluted = shown_rgb(blue, 2.0, false, 8);
  EXPECT_GT(diluted.minCoeff(), blue.minCoeff() + 0.05) << "uncompensated, the stretched sheet is lighter";
  // With one pass allowed, a colour needing 2 x its density cannot be made up for entirely.
  const Eigen::Vector3d clamped = shown_rgb(Eigen::Vector3d(0, 0, 0), 2.0, true, 1);
  EXPECT_NEAR(clamped.x(), 0.5, 1e-12) << "black at A'/A = 2, clamped to one pass, shows as 50 % grey";
}

TEST(ColorError, DeltaE2000ComesFromLittleCms)
{
  EXPECT_NEAR(delta_e_2000(Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(1, 1, 1)), 0.0, 1e-9);
  const double red_blue = delta_e_2000(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 1));
  EXPECT_GT(red_blue, 40.0);
  const double near_grey = delta_e_2000(Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Vector3d(0.52, 0.5, 0.5));
  EXPECT_GT(near_grey, 0.1);
  EXPECT_LT(near_grey, 3.0);
}

// The sheet draped straight down onto the surface z = height(x, y), every vertex attached, each
// triangle's A'/A its formed area over its rest area.
FormedSheet draped(SheetMesh sheet, const std::function<double(double, double)>& height)
{
  FormedSheet f;
  f.sheet = std::move(sheet);
  const auto n = f.sheet.rest_mm.rows();
  f.positions_mm.resize(n, 3);
  f.attached_step.assign(static_cast<std::size_t>(n), 1);
  for (Eigen::Index v = 0; v < n; ++v) {
    const double x = f.sheet.rest_mm(v, 0), y = f.sheet.rest_mm(v, 1);
    f.positions_mm.row(v) << x, y, height(x, y);
  }
  const auto m = f.sheet.triangles.rows();
  f.area_ratio.resize(m);
  f.thickness_mm.resize(m);
  for (Eigen::Index t = 0; t < m; ++t) {
    auto p3 = [&](int k) { return Eigen::Vector3d(f.positions_mm.row(f.sheet.triangles(t, k)).transpose()); };
    auto p2 = [&](int k) {
      return Eigen::Vector3d(f.sheet.rest_mm(f.sheet.triangles(t, k), 0),
                             f.sheet.rest_mm(f.sheet.triangles(t, k), 1), 0.0);
    };
    const double formed = (p3(1) - p3(0)).cross(p3(2) - p3(0)).norm();
    const double rest = (p2(1) - p2(0)).cross(p2(2) - p2(0)).norm();
    f.area_ratio[t] = formed / rest;
    f.thickness_mm[t] = 1.0 / f.area_ratio[t];
  }
  return f;
}

ColorError error_of(const FormedSheet& f, const Mold& mold, bool compensate, double thin_sheet_mm = 0.25)
{
  const testing::BruteForceMold target(mold.vertices_mm, mold.faces);
  PatternTexture texture;
  texture.texture = solid_texture(Eigen::Vector3d(0.2, 0.4, 0.8));
  texture.planar_uv = true;
  PatternOptions options;
  options.dpi = 60;
  options.compensate = compensate;
  const Pattern p = compute_pattern(f, mold, target, texture, options);
  return predict_color_error(p, f, mold, compensate, thin_sheet_mm);
}

TEST(ColorError, CompensationLowersTheErrorOnAConeWallAndAFlatTileHasNone)
{
  // A 45 degree wall: A'/A = sqrt(2) there.
  const double r0 = 20.0, r1 = 8.0, height = 12.0;
  const Mold cone = testing::truncated_cone_mold(r0, r1, height, 48);
  const FormedSheet on_cone = draped(testing::grid_sheet(50.0, 60), [&](double x, double y) {
    const double r = std::hypot(x, y);
    return r <= r1 ? height : (r >= r0 ? 0.0 : height * (r0 - r) / (r0 - r1));
  });
  const ColorError with = error_of(on_cone, cone, true);
  const ColorError without = error_of(on_cone, cone, false);
  EXPECT_TRUE(with.plan_compensates);
  EXPECT_FALSE(without.plan_compensates);
  // Both modes are predicted from either pattern; the plan's mode is the one the map shows.
  EXPECT_NEAR(with.uncompensated.mean_de, without.planned().mean_de, 0.05);
  EXPECT_GT(without.planned().mean_de, 3.0) << "a diluted wall is visibly lighter";
  EXPECT_LT(with.planned().mean_de, 0.5 * without.planned().mean_de);
  EXPECT_GT(without.planned().fraction_above, with.planned().fraction_above);
  EXPECT_GT(with.covered_area_mm2, 0.8 * with.model_area_mm2);

  const Mold tile = testing::box_mold(-15, 15, -15, 15, 2);
  // Beyond the tile's edge the sheet slopes gently (1 in 5) to the bed, off the tile's sides.
  const FormedSheet on_tile = draped(testing::grid_sheet(40.0, 40), [](double x, double y) {
    const double outside = std::max(std::abs(x), std::abs(y)) - 15.0;
    return std::max(0.0, 2.0 - 0.2 * std::max(0.0, outside));
  });
  const ColorError flat = error_of(on_tile, tile, false);
  EXPECT_LT(flat.compensated.p95_de, 0.5);
  EXPECT_LT(flat.uncompensated.p95_de, 1.0) << "below a just noticeable difference";
  EXPECT_GT(flat.unreached_area_mm2, 0.25 * 4 * 30 * 2) << "the sheet bridges most of the tile's sides";
  EXPECT_LT(flat.unreached_area_mm2, 4 * 30 * 2 + 10.0);

  // The map marks sheet thinner than the threshold: none at 0.25 mm, every covered cell at 2 mm.
  auto flagged = [](const ColorError& e) {
    return std::count(e.map_flagged.begin(), e.map_flagged.end(), 1);
  };
  auto covered = [](const ColorError& e) {
    return std::count_if(e.map_de.begin(), e.map_de.end(), [](float de) { return de >= 0.0f; });
  };
  EXPECT_EQ(flagged(flat), 0);
  const ColorError thin = error_of(on_tile, tile, false, 2.0);
  EXPECT_GT(covered(thin), 100);
  EXPECT_EQ(flagged(thin), covered(thin));

  const fs::path png = fs::path(THERMOFORM_BINARY_DIR) / "color_error_test.png";
  write_color_error_png(png.string(), without, on_cone, cone);
  EXPECT_GT(fs::file_size(png), 5000u);
}

}  // namespace
}  // namespace thermoform::sim
