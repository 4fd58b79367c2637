#include "pattern/pattern.hpp"

#include <fmt/format.h>
#include <png.h>
#include <tiffio.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "distance/mold_distance.hpp"
#include "mesh/mold_shapes.hpp"
#include "pattern/pattern_output.hpp"
#include "pattern/previews.hpp"
#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;
using testing::BruteForceMold;
using testing::grid_sheet;

fs::path scratch_dir()
{
  const fs::path dir = fs::path(THERMOFORM_BINARY_DIR) / "pattern_test";
  fs::create_directories(dir);
  return dir;
}

// The sheet formed straight down: each vertex above its rest point at the
// height `z_at(x, y)`, every vertex attached.
FormedSheet formed_at_heights(SheetMesh sheet, const std::function<double(double, double)>& z_at)
{
  FormedSheet f;
  f.sheet = std::move(sheet);
  const auto n = f.sheet.rest_mm.rows();
  f.positions_mm.resize(n, 3);
  f.attached_step.assign(static_cast<std::size_t>(n), 1);
  for (Eigen::Index v = 0; v < n; ++v) {
    const double x = f.sheet.rest_mm(v, 0), y = f.sheet.rest_mm(v, 1);
    f.positions_mm.row(v) << x, y, z_at(x, y);
  }
  return f;
}

// Height of a truncated cone (base radius r0 on the bed, top radius r1) above (x, y).
double cone_height(double x, double y, double r0, double r1, double height)
{
  const double r = std::hypot(x, y);
  return r <= r1 ? height : (r >= r0 ? 0.0 : height * (r0 - r) / (r0 - r1));
}

// A sheet laid over a 30 x 30 x 10 box: vertices over the top sit on it, the
// others on the bed, all attached, every triangle stretched by `ratio`.
FormedSheet sheet_on_box(double ratio)
{
  FormedSheet f;
  f.sheet = grid_sheet(40.0, 40);
  const auto n = f.sheet.rest_mm.rows();
  f.positions_mm.resize(n, 3);
  f.attached_step.assign(n, 1);
  for (Eigen::Index v = 0; v < n; ++v) {
    const double x = f.sheet.rest_mm(v, 0), y = f.sheet.rest_mm(v, 1);
    const bool top = std::abs(x) <= 15.0 && std::abs(y) <= 15.0;
    f.positions_mm.row(v) << x, y, top ? 10.0 : 0.0;
  }
  f.area_ratio = Eigen::VectorXd::Constant(f.sheet.triangles.rows(), ratio);
  f.thickness_mm = Eigen::VectorXd::Ones(f.sheet.triangles.rows());
  return f;
}

PatternTexture solid(const Eigen::Vector3d& rgb)
{
  PatternTexture t;
  t.texture = solid_texture(rgb);
  t.planar_uv = true;
  return t;
}

TEST(PatternCompute, CompensationDoublesDensityWhereTheSheetDoubledItsArea)
{
  const Mold mold = testing::box_mold(-15, 15, -15, 15, 10);
  const BruteForceMold target(mold.vertices_mm, mold.faces);
  PatternOptions options;
  options.dpi = 50;
  const PatternTexture blue = solid({0.0, 0.2, 1.0});  // C = 1, M = 0.8, Y = 0, K = 0
  const std::array<double, 4> target_cmyk = rgb_to_cmyk({0.0, 0.2, 1.0});
  const Pattern plain = [&] {
    PatternOptions o = options;
    o.compensate = false;
    return compute_pattern(sheet_on_box(2.0), mold, target, blue, o);
  }();
  const Pattern compensated = compute_pattern(sheet_on_box(2.0), mold, target, blue, options);
  EXPECT_EQ(plain.passes, 1);
  EXPECT_EQ(compensated.passes, 2);
  ASSERT_EQ(plain.covered, compensated.covered);
  int covered = 0;
  for (std::size_t i = 0; i < plain.covered.size(); ++i) {
    if (plain.covered[i] == 0) {
      EXPECT_EQ(compensated.cmyk[4 * i], 0.0f);
      continue;
    }
    ++covered;
    for (int c = 0; c < 4; ++c) {
      EXPECT_NEAR(plain.cmyk[4 * i + c], target_cmyk[c], 1e-5);
      const double printed = compensated.pass_density(i, c, 1) + compensated.pass_density(i, c, 2);
      EXPECT_NEAR(printed, 2.0 * target_cmyk[c], 1e-5);
    }
  }
  // The covered area is the box's top (30 x 30 mm) and, at most, the 1 mm band
  // where this coarse sheet hangs from the top's edge within reach of the sides.
  const double pixel_area = plain.pixel_mm() * plain.pixel_mm();
  EXPECT_GT(covered * pixel_area, 900.0 - 4 * 30.0 * plain.pixel_mm());
  EXPECT_LT(covered * pixel_area, 32.0 * 32.0);
  EXPECT_EQ(plain.width_px, static_cast<int>(std::lround(40.0 / 25.4 * 50)));
}

TEST(PatternCompute, BlankWhereTheSheetIsFreeOrOnTheBed)
{
  const Mold mold = testing::box_mold(-15, 15, -15, 15, 10);
  const BruteForceMold target(mold.vertices_mm, mold.faces);
  FormedSheet f = sheet_on_box(1.0);
  // Free the sheet over the box's left half.
  for (Eigen::Index v = 0; v < f.sheet.rest_mm.rows(); ++v) {
    if (f.sheet.rest_mm(v, 0) < 0) {
      f.attached_step[v] = -1;
    }
  }
  PatternOptions options;
  options.dpi = 50;
  const Pattern p = compute_pattern(f, mold, target, solid({1, 0, 0}), options);
  for (int y = 0; y < p.height_px; ++y) {
    for (int x = 0; x < p.width_px; ++x) {
      const double mx = p.x_min_mm + (x + 0.5) * p.pixel_mm();
      const double my = p.y_max_mm - (y + 0.5) * p.pixel_mm();
      const bool on = p.covered[static_cast<std::size_t>(y) * p.width_px + x] != 0;
      if (mx < 0.0 || std::abs(mx) > 16.0 || std::abs(my) > 16.0) {
        EXPECT_FALSE(on) << mx << ", " << my;
      } else if (mx > 1.0 && std::abs(mx) < 14.0 && std::abs(my) < 14.0) {
        EXPECT_TRUE(on) << mx << ", " << my;
      }
    }
  }
}

TEST(PatternCompute, GridOnAConeLandsWhereTheTextureHasIt)
{
  // The sheet draped straight down onto a truncated cone (formed point = the
  // cone surface above the rest point), a 10-cell grid projected from above
  // over the 40 mm footprint. Seen from above each vertical grid line sits at
  // x = -20 + 4 k mm; measure where the dark runs of the pattern are.
  const double r0 = 20.0, r1 = 8.0, height = 12.0;
  Mold mold = testing::truncated_cone_mold(r0, r1, height, 64);
  const BruteForceMold target(mold.vertices_mm, mold.faces);
  FormedSheet f = formed_at_heights(grid_sheet(60.0, 120),
                                    [&](double x, double y) { return cone_height(x, y, r0, r1, height); });
  f.area_ratio = Eigen::VectorXd::Ones(f.sheet.triangles.rows());
  PatternTexture grid;
  grid.texture = grid_texture(10, 0.1, 1000);
  grid.planar_uv = false;  // the cone's own UVs are the top-view projection
  PatternOptions options;
  options.dpi = 150;
  const Pattern p = compute_pattern(f, mold, target, grid, options);
  double error_sum = 0.0;
  int runs = 0;
  for (int y = 0; y < p.height_px; y += 7) {
    const double my = p.y_max_mm - (y + 0.5) * p.pixel_mm();
    int start = -1;
    for (int x = 0; x <= p.width_px; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * p.width_px + x;
      const bool dark = x < p.width_px && p.covered[i] != 0 && p.cmyk[4 * i + 3] > 0.5f;
      if (dark && start < 0) {
        start = x;
      } else if (!dark && start >= 0) {
        const double centre = p.x_min_mm + 0.5 * (start + x) * p.pixel_mm();
        const double mx_inner = std::sqrt(std::max(0.0, r0 * r0 - my * my));
        // Runs along a horizontal grid line are not crossings; skip them and the rim.
        if ((x - start) * p.pixel_mm() < 2.0 && std::abs(centre) < mx_inner - 1.0) {
          const double k = std::round((centre + 20.0) / 4.0);
          error_sum += std::abs(centre - (-20.0 + 4.0 * k));
          ++runs;
        }
        start = -1;
      }
    }
  }
  ASSERT_GT(runs, 50);
  EXPECT_LT(error_sum / runs, 0.5);
}

// Recomputes every pixel of `p` the slow way (its formed point, one
// whole-mold query of `target`, the same blanking rules) and compares.
void expect_same_as_whole_mold_queries(const Pattern& p, const FormedSheet& f, const Mold& mold,
                                       const CollisionTarget& target, const PatternTexture& grid,
                                       const PatternOptions& options)
{
  int covered = 0, blank_on_sheet = 0, mismatched = 0;
  for (int y = 0; y < p.height_px; ++y) {
    for (int x = 0; x < p.width_px; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * p.width_px + x;
      const int t = p.triangle[i];
      if (t < 0) {
        EXPECT_EQ(p.covered[i], 0);
        continue;
      }
      const Eigen::Vector2d q(p.x_min_mm + (x + 0.5) * p.pixel_mm(), p.y_max_mm - (y + 0.5) * p.pixel_mm());
      const Eigen::Vector3d w =
          testing::barycentric(q, f.sheet.rest_mm.row(f.sheet.triangles(t, 0)).transpose(),
                               f.sheet.rest_mm.row(f.sheet.triangles(t, 1)).transpose(),
                               f.sheet.rest_mm.row(f.sheet.triangles(t, 2)).transpose());
      ASSERT_GT(w.minCoeff(), -1e-6) << "pixel " << x << ", " << y << " is not in its triangle " << t;
      Eigen::Vector3d formed = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        formed += w[k] * f.positions_mm.row(f.sheet.triangles(t, k)).transpose();
      }
      const SurfaceSample s = target.nearest(formed);
      // compute_pattern() also blanks triangles whose three corners are nearest to the bed.
      bool all_on_bed = true;
      for (int k = 0; k < 3; ++k) {
        all_on_bed = all_on_bed &&
                     target.nearest(f.positions_mm.row(f.sheet.triangles(t, k)).transpose()).mold_face < 0;
      }
      const bool expect_covered =
          !all_on_bed && s.mold_face >= 0 && std::abs(s.signed_distance_mm) <= options.max_distance_mm;
      if (expect_covered != (p.covered[i] != 0)) {
        ++mismatched;  // allowed only at the reach boundary, where float weights can tip it
        EXPECT_NEAR(std::abs(s.signed_distance_mm), options.max_distance_mm, 1e-4) << x << ", " << y;
        continue;
      }
      if (!expect_covered) {
        ++blank_on_sheet;
        continue;
      }
      ++covered;
      const std::array<double, 4> cmyk =
          rgb_to_cmyk(grid.texture.sample(mold_uv(mold, s.mold_face, s.closest_point_mm, grid)));
      for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(p.cmyk[4 * i + k], cmyk[k], 2e-3) << x << ", " << y;
      }
    }
  }
  EXPECT_GT(covered, 1000);
  EXPECT_GT(blank_on_sheet, 1000);
  EXPECT_LE(mismatched, 3);
}

TEST(PatternCompute, FaceGridSearchAgreesWithAWholeMoldQueryPerPixel)
{
  // compute_pattern() searches only the mold faces near each sheet triangle.
  // Recompute every pixel the slow way (its formed point, one whole-mold
  // query, the same blanking rules) and compare. The sheet is the draped cone
  // lifted by a wave of +-1.3 mm, so pixels lie outside, inside, within and
  // beyond the 1 mm reach, and some are nearer to the bed.
  const double r0 = 20.0, r1 = 8.0, height = 12.0;
  const Mold mold = testing::truncated_cone_mold(r0, r1, height, 48);
  const BruteForceMold target(mold.vertices_mm, mold.faces);
  FormedSheet f = formed_at_heights(grid_sheet(50.0, 50), [&](double x, double y) {
    return cone_height(x, y, r0, r1, height) + 0.2 + 1.1 * std::sin(0.7 * x) * std::cos(0.5 * y);
  });
  f.area_ratio = Eigen::VectorXd::Constant(f.sheet.triangles.rows(), 1.0);
  PatternTexture grid;
  grid.texture = grid_texture(10, 0.1, 500);
  PatternOptions options;
  options.dpi = 60;
  const Pattern p = compute_pattern(f, mold, target, grid, options);
  expect_same_as_whole_mold_queries(p, f, mold, target, grid, options);
}

TEST(PatternCompute, FineMoldFallsBackToTreeQueriesWithTheSameResult)
{
  // A block whose top is a 0.2 mm grid with a dent (about 80k faces): each
  // 1 mm sheet cell's grown box holds more faces than the per-pixel scan is
  // worth, so compute_pattern() asks the MoldDistance tree (warm-started from
  // the neighbouring pixel) instead. Same check against one query per pixel.
  MachineProfile machine;
  const Mold mold = make_block_with_dents(40, 40, 10, {Dent{5.0, -3.0, 8.0, 2.0}}, machine, 0.2);
  ASSERT_GT(mold.faces.rows(), 50000);
  const MoldDistance target(mold);
  FormedSheet f = formed_at_heights(grid_sheet(50.0, 50), [](double x, double y) {
    const bool top = std::abs(x) <= 20.0 && std::abs(y) <= 20.0;
    return top ? 10.3 + 0.8 * std::sin(0.9 * x) * std::cos(0.6 * y) : 0.5;
  });
  f.area_ratio = Eigen::VectorXd::Constant(f.sheet.triangles.rows(), 1.0);
  TextureRequest request;
  request.grid = true;
  const PatternTexture grid = choose_pattern_texture(mold, request);
  PatternOptions options;
  options.dpi = 60;
  const Pattern p = compute_pattern(f, mold, target, grid, options);
  expect_same_as_whole_mold_queries(p, f, mold, target, grid, options);
}

TEST(PatternCompute, DensityBeyondMaxPassesIsClampedAndReported)
{
  const Mold mold = testing::box_mold(-15, 15, -15, 15, 10);
  const BruteForceMold target(mold.vertices_mm, mold.faces);
  FormedSheet f = sheet_on_box(1.0);
  // One broken triangle (as an unconverged step can leave) with A'/A = 3000 over the top face.
  Eigen::Index broken = -1;
  for (Eigen::Index t = 0; t < f.sheet.triangles.rows() && broken < 0; ++t) {
    if (f.sheet.rest_mm.row(f.sheet.triangles(t, 0)).norm() < 3.0) {
      broken = t;
    }
  }
  ASSERT_GE(broken, 0);
  f.area_ratio[broken] = 3000.0;
  PatternOptions options;
  options.dpi = 200;
  const Pattern p = compute_pattern(f, mold, target, solid({0.0, 0.0, 0.0}), options);  // K = 1
  EXPECT_EQ(p.passes, options.max_passes);
  EXPECT_GT(p.clamped_pixels, 0);
  int broken_pixels = 0;
  for (std::size_t i = 0; i < p.covered.size(); ++i) {
    EXPECT_LE(p.cmyk[4 * i + 3], static_cast<float>(options.max_passes));
    if (p.triangle[i] == broken && p.covered[i] != 0) {
      ++broken_pixels;
      EXPECT_EQ(p.cmyk[4 * i + 3], static_cast<float>(options.max_passes));
    } else if (p.covered[i] != 0) {
      EXPECT_NEAR(p.cmyk[4 * i + 3], 1.0f, 1e-6f);
    }
  }
  EXPECT_EQ(broken_pixels, p.clamped_pixels);
  const bool warned = std::any_of(p.warnings.begin(), p.warnings.end(), [&](const std::string& w) {
    return w.find(fmt::format("{} pattern pixels need more than 8 print passes", p.clamped_pixels)) !=
           std::string::npos;
  });
  EXPECT_TRUE(warned);
  options.max_passes = 0;
  EXPECT_THROW((void)compute_pattern(f, mold, target, solid({0.0, 0.0, 0.0}), options), InputError);
}

TEST(PatternCompute, WrappedUvsAreCountedAndReported)
{
  Mold mold = testing::box_mold(-15, 15, -15, 15, 10);
  mold.corner_uv = Positions2::Constant(3 * mold.faces.rows(), 2, 1.5);
  const BruteForceMold target(mold.vertices_mm, mold.faces);
  PatternTexture t;
  t.texture = grid_texture();
  PatternOptions options;
  options.dpi = 30;
  const Pattern p = compute_pattern(sheet_on_box(1.0), mold, target, t, options);
  EXPECT_GT(p.wrapped_pixels, 0);
  ASSERT_EQ(p.warnings.size(), 1u);
  EXPECT_NE(p.warnings[0].find("wrapped"), std::string::npos);
}

TEST(PatternCompute, DpiOutOfRangeIsAnInputError)
{
  const Mold mold = testing::box_mold(-15, 15, -15, 15, 10);
  const BruteForceMold target(mold.vertices_mm, mold.faces);
  PatternOptions options;
  options.dpi = 0;
  EXPECT_THROW((void)compute_pattern(sheet_on_box(1.0), mold, target, solid({1, 1, 1}), options), InputError);
}

TEST(PatternOutput, FilesCarryTheirPhysicalSize)
{
  const Mold mold = testing::box_mold(-15, 15, -15, 15, 10);
  const BruteForceMold target(mold.vertices_mm, mold.faces);
  PatternOptions options;
  options.dpi = 60;
  const Pattern p = compute_pattern(sheet_on_box(1.6), mold, target, solid({0.0, 0.2, 1.0}), options);
  ASSERT_EQ(p.passes, 2);
  const fs::path dir = scratch_dir();

  write_pattern_png((dir / "pattern.png").string(), p);
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  ASSERT_NE(png_image_begin_read_from_file(&image, (dir / "pattern.png").c_str()), 0);
  EXPECT_EQ(static_cast<int>(image.width), p.width_px);
  png_image_free(&image);
  // pHYs: read with the full API.
  {
    FILE* file = std::fopen((dir / "pattern.png").c_str(), "rb");
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    png_init_io(png, file);
    png_read_info(png, info);
    png_uint_32 rx = 0, ry = 0;
    int unit = 0;
    ASSERT_NE(png_get_pHYs(png, info, &rx, &ry, &unit), 0u);
    EXPECT_EQ(unit, PNG_RESOLUTION_METER);
    EXPECT_NEAR(rx, 60 / 0.0254, 1.0);
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(file);
  }

  const auto tiffs = write_pattern_tiffs(dir.string(), p);
  ASSERT_EQ(tiffs.size(), 2u);
  for (const std::string& path : tiffs) {
    TIFF* tiff = TIFFOpen(path.c_str(), "r");
    ASSERT_NE(tiff, nullptr) << path;
    std::uint16_t photometric = 0, samples = 0, unit = 0;
    float xres = 0;
    std::uint32_t width = 0;
    TIFFGetField(tiff, TIFFTAG_PHOTOMETRIC, &photometric);
    TIFFGetField(tiff, TIFFTAG_SAMPLESPERPIXEL, &samples);
    TIFFGetField(tiff, TIFFTAG_RESOLUTIONUNIT, &unit);
    TIFFGetField(tiff, TIFFTAG_XRESOLUTION, &xres);
    TIFFGetField(tiff, TIFFTAG_IMAGEWIDTH, &width);
    EXPECT_EQ(photometric, PHOTOMETRIC_SEPARATED);
    EXPECT_EQ(samples, 4);
    EXPECT_EQ(unit, RESUNIT_INCH);
    EXPECT_FLOAT_EQ(xres, 60.0f);
    EXPECT_EQ(static_cast<int>(width), p.width_px);
    // The centre pixel is on the box top: pass 1 full cyan, pass 2 the remaining 0.6.
    std::vector<std::uint8_t> row(TIFFScanlineSize(tiff));
    for (int y = 0; y <= p.height_px / 2; ++y) {  // LZW strips read in order
      ASSERT_EQ(TIFFReadScanline(tiff, row.data(), static_cast<std::uint32_t>(y), 0), 1);
    }
    const int cyan = row[4 * (p.width_px / 2)];
    EXPECT_NEAR(cyan, path == tiffs[0] ? 255 : 0.6 * 255, 1.0) << path;
    TIFFClose(tiff);
  }

  write_pattern_pdf((dir / "pattern.pdf").string(), p, "box");
  std::ifstream pdf(dir / "pattern.pdf", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(pdf)), {});
  EXPECT_EQ(bytes.rfind("%PDF", 0), 0u);
  EXPECT_NE(bytes.find("/MediaBox [ 0 0 595.27"), std::string::npos);
  EXPECT_NE(bytes.find("/Count 2"), std::string::npos) << "one page per pass";
  EXPECT_NE(bytes.find("/Width " + std::to_string(p.width_px)), std::string::npos);

  write_stretch_map_png((dir / "stretch_map.png").string(), p);
  EXPECT_GT(fs::file_size(dir / "stretch_map.png"), 1000u);
  EXPECT_FALSE(fs::exists(dir / "stretch_map.png.tmp"));
}

TEST(PatternOutput, UnwritablePathIsAnError)
{
  Pattern p;
  p.width_px = p.height_px = 1;
  p.cmyk = {0, 0, 0, 0};
  p.covered = {0};
  EXPECT_THROW(write_pattern_png("/nonexistent-dir/pattern.png", p), std::runtime_error);
}

}  // namespace
}  // namespace thermoform::sim
