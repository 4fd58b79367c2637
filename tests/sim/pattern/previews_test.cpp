// The pictures carry what a reader needs: a title, a scale bar in mm, a legend.
#include "pattern/previews.hpp"

#include <png.h>

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

struct Picture {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  [[nodiscard]] Eigen::Vector3d at(int x, int y) const
  {
    const std::size_t i = 3 * (static_cast<std::size_t>(y) * width + x);
    return Eigen::Vector3d(rgb[i], rgb[i + 1], rgb[i + 2]) / 255.0;
  }
};

Picture read_png(const fs::path& path)
{
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  EXPECT_NE(png_image_begin_read_from_file(&image, path.c_str()), 0) << path;
  image.format = PNG_FORMAT_RGB;
  Picture p;
  p.width = static_cast<int>(image.width);
  p.height = static_cast<int>(image.height);
  p.rgb.resize(PNG_IMAGE_SIZE(image));
  EXPECT_NE(png_image_finish_read(&image, nullptr, p.rgb.data(), 0, nullptr), 0) << path;
  return p;
}

/// Longest run of black pixels in any of the bottom `rows` rows, in px.
int longest_black_run(const Picture& p, int rows)
{
  int best = 0;
  for (int y = p.height - rows; y < p.height; ++y) {
    int run = 0;
    for (int x = 0; x < p.width; ++x) {
      run = p.at(x, y).maxCoeff() < 0.05 ? run + 1 : 0;
      best = std::max(best, run);
    }
  }
  return best;
}

/// Is `px` px at `px_per_mm` a length of 1, 2 or 5 x 10^k mm (within a pixel)?
bool round_length(int px, double px_per_mm)
{
  for (double decade = 0.01; decade <= 1e4; decade *= 10) {
    for (double m : {1.0, 2.0, 5.0}) {
      if (std::abs(m * decade * px_per_mm - px) <= 1.5) {
        return true;
      }
    }
  }
  return false;
}

/// Dark pixels in the top `rows` rows (the title's text).
int dark_pixels_on_top(const Picture& p, int rows)
{
  int n = 0;
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < p.width; ++x) {
      n += p.at(x, y).maxCoeff() < 0.3 ? 1 : 0;
    }
  }
  return n;
}

/// Pixels within `tolerance` of `rgb` in rows [y0, y1) (all rows by default).
int count_color(const Picture& p, const Eigen::Vector3d& rgb, double tolerance = 0.03, int y0 = 0,
                int y1 = -1)
{
  int n = 0;
  for (int y = y0; y < (y1 < 0 ? p.height : y1); ++y) {
    for (int x = 0; x < p.width; ++x) {
      n += (p.at(x, y) - rgb).cwiseAbs().maxCoeff() < tolerance ? 1 : 0;
    }
  }
  return n;
}

TEST(StretchMap, HasATitleAndAScaleBarInMm)
{
  Pattern p;
  p.dpi = 100;
  p.width_px = 300;
  p.height_px = 200;
  const std::size_t n = 300 * 200;
  p.triangle.assign(n, 0);
  p.area_ratio.assign(n, 1.5f);
  const fs::path path = fs::path(THERMOFORM_BINARY_DIR) / "stretch_map_scale_test.png";
  write_stretch_map_png(path.string(), p);
  const Picture picture = read_png(path);
  EXPECT_GT(dark_pixels_on_top(picture, 28), 100) << "a title";
  const int bar = longest_black_run(picture, 20);
  EXPECT_GT(bar, 30);
  EXPECT_TRUE(round_length(bar, 100 / 25.4)) << bar << " px at " << 100 / 25.4 << " px/mm";
}

TEST(VentsPreview, LegendNamesMergedAndPlateVentedOutlinesAndTheScaleIsInMm)
{
  const Mold box = testing::box_mold(-20, 20, -20, 20, 20);
  const SheetMesh sheet = testing::grid_sheet(60, 30);
  // One pocket over 3 x 3 cells of the sheet beside the box, merged into its parent (not kept, not dropped).
  AirPocketForest forest;
  forest.pockets.resize(1);
  AirPocket& merged = forest.pockets[0];
  for (int row = 2; row < 5; ++row) {
    for (int col = 2; col < 5; ++col) {
      merged.triangles.push_back(2 * (row * 30 + col));
      merged.triangles.push_back(2 * (row * 30 + col) + 1);
    }
  }
  for (int t : merged.triangles) {
    for (int k = 0; k < 3; ++k) {
      const int v = sheet.triangles(t, k);
      if (std::find(merged.region_vertices.begin(), merged.region_vertices.end(), v) ==
          merged.region_vertices.end()) {
        merged.region_vertices.push_back(v);
      }
    }
  }
  merged.birth_positions_mm.resize(static_cast<Eigen::Index>(merged.region_vertices.size()), 3);
  for (std::size_t i = 0; i < merged.region_vertices.size(); ++i) {
    merged.birth_positions_mm.row(static_cast<Eigen::Index>(i))
        << sheet.rest_mm.row(merged.region_vertices[i]),
        0;
  }
  const fs::path path = fs::path(THERMOFORM_BINARY_DIR) / "vents_preview_legend_test.png";
  const double px_per_mm = 6.0;
  write_vents_preview_png(path.string(), box, sheet, forest, VentPlan{}, px_per_mm);
  const Picture with_pocket = read_png(path);
  forest.pockets[0].dropped = true;  // dropped pockets are not drawn: only the legend's sample is left
  write_vents_preview_png(path.string(), box, sheet, forest, VentPlan{}, px_per_mm);
  const Picture legend_only = read_png(path);
  const Eigen::Vector3d grey(0.55, 0.55, 0.55), blue(0.2, 0.5, 0.9), orange(0.95, 0.55, 0.1);
  EXPECT_GT(count_color(legend_only, grey), 10) << "the legend shows the merged-pocket sample";
  EXPECT_GT(count_color(legend_only, blue), 10) << "the legend shows the plate-vented sample";
  EXPECT_GT(count_color(legend_only, orange), 10) << "the legend shows the vented sample";
  // Where the pocket is (x and y in [-26, -20] mm: 6 px/mm, below the 28 px title band), the picture
  // shows the plain background without it and the grey outline with it.
  auto grey_pixels = [](const Picture& p) {
    int n = 0;
    for (int y = 28 + 50 * 6 + 2; y < 28 + 56 * 6 - 2; ++y) {
      for (int x = 4 * 6 - 2; x < 10 * 6 - 2; ++x) {
        const Eigen::Vector3d c = p.at(x, y);
        n += c.maxCoeff() < 0.85 && c.maxCoeff() - c.minCoeff() < 0.05 ? 1 : 0;
      }
    }
    return n;
  };
  EXPECT_EQ(grey_pixels(legend_only), 0);
  EXPECT_GT(grey_pixels(with_pocket), 20) << "the merged pocket's outline is drawn in grey";
  EXPECT_GT(dark_pixels_on_top(legend_only, 28), 100) << "a title";
  const int bar = longest_black_run(legend_only, 20);
  EXPECT_TRUE(round_length(bar, px_per_mm)) << bar << " px at " << px_per_mm << " px/mm";
}

}  // namespace
}  // namespace thermoform::sim
