// formability.png: each finding is drawn in its kind's colour where it is, the legend lists the kinds,
// and the picture is written whole or not at all.

#include "formability/formability_picture.hpp"

#include <cairo.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "mesh/mold_shapes.hpp"
#include "support/mold_test_meshes.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

/// Pixels of `png` within `tolerance` (0..255 per channel) of `rgb` (0..1), in columns [x0, x1).
int pixels_of_color(const fs::path& png, double r, double g, double b, int x0 = 0, int x1 = 1 << 30)
{
  cairo_surface_t* s = cairo_image_surface_create_from_png(png.c_str());
  EXPECT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS) << png;
  const int w = cairo_image_surface_get_width(s);
  const int h = cairo_image_surface_get_height(s);
  const int stride = cairo_image_surface_get_stride(s);
  const unsigned char* data = cairo_image_surface_get_data(s);
  int count = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = std::max(0, x0); x < std::min(w, x1); ++x) {
      std::uint32_t px = 0;
      std::memcpy(&px, data + y * stride + 4 * x, 4);
      const int pr = (px >> 16) & 0xff;
      const int pg = (px >> 8) & 0xff;
      const int pb = px & 0xff;
      if (std::abs(pr - static_cast<int>(r * 255)) <= 3 && std::abs(pg - static_cast<int>(g * 255)) <= 3 &&
          std::abs(pb - static_cast<int>(b * 255)) <= 3) {
        ++count;
      }
    }
  }
  cairo_surface_destroy(s);
  return count;
}

TEST(FormabilityPicture, FindingsAreMarkedInTheirKindsColourOnBothViews)
{
  const test_meshes::TempDir dir;
  const Mold mold = make_truncated_cone();
  FormabilityFinding web;
  web.kind = "web";
  web.severity = FindingSeverity::warning;
  web.position_mm = Eigen::Vector3d(0.0, 0.0, 30.0);  // the cone's top
  web.message = "web: a test finding";
  const fs::path with = dir.path() / "with.png";
  const fs::path without = dir.path() / "without.png";
  write_formability_png(with, mold, {web}, "cone.stl");
  write_formability_png(without, mold, {}, "cone.stl");

  cairo_surface_t* s = cairo_image_surface_create_from_png(with.c_str());
  EXPECT_EQ(cairo_image_surface_get_width(s), 2 * 380 + 420);
  cairo_surface_destroy(s);
  // The web's blue: a marker (radius 8 px: about 200 px) in each view panel (380 px wide) and the
  // legend's dot (radius 4 px: about 40 px) beside them.
  EXPECT_GT(pixels_of_color(with, 0.15, 0.35, 0.9, 0, 380), 100);
  EXPECT_GT(pixels_of_color(with, 0.15, 0.35, 0.9, 380, 760), 100);
  EXPECT_GT(pixels_of_color(with, 0.15, 0.35, 0.9, 760), 15);
  EXPECT_EQ(pixels_of_color(without, 0.15, 0.35, 0.9), 0);
}

TEST(FormabilityPicture, AnUnwritablePathIsAnInputErrorAndLeavesNoFile)
{
  const test_meshes::TempDir dir;
  const fs::path target = dir.path() / "missing" / "formability.png";
  EXPECT_THROW(write_formability_png(target, make_truncated_cone(), {}, "cone.stl"), InputError);
  EXPECT_FALSE(fs::exists(target));
}

}  // namespace
}  // namespace thermoform::sim
