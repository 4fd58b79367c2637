#include "preview/preview.hpp"

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kR0 = 20.0, kR1 = 8.0, kHeight = 12.0;

// The sheet draped straight down onto the truncated cone, all attached, A'/A 1 (the colours are the point).
FormedSheet draped_on_cone()
{
  FormedSheet f;
  f.sheet = testing::grid_sheet(56.0, 40);
  const auto n = f.sheet.rest_mm.rows();
  f.positions_mm.resize(n, 3);
  f.attached_step.assign(static_cast<std::size_t>(n), 1);
  for (Eigen::Index v = 0; v < n; ++v) {
    const double x = f.sheet.rest_mm(v, 0), y = f.sheet.rest_mm(v, 1), r = std::hypot(x, y);
    const double z = r <= kR1 ? kHeight : (r >= kR0 ? 0.0 : kHeight * (kR0 - r) / (kR0 - kR1));
    f.positions_mm.row(v) << x, y, z + 0.3;
  }
  f.area_ratio = Eigen::VectorXd::Ones(f.sheet.triangles.rows());
  f.thickness_mm = Eigen::VectorXd::Ones(f.sheet.triangles.rows());
  return f;
}

// The cone's UVs are the top view over [-r0, r0]^2: `color(u, v)` paints that square.
PatternTexture painted(const std::function<Eigen::Vector3d(double, double)>& color)
{
  constexpr int kSide = 256;
  std::vector<std::uint8_t> rgb;
  for (int y = 0; y < kSide; ++y) {
    for (int x = 0; x < kSide; ++x) {
      const Eigen::Vector3d c = color((x + 0.5) / kSide, 1.0 - (y + 0.5) / kSide);
      for (int k = 0; k < 3; ++k) {
        rgb.push_back(static_cast<std::uint8_t>(std::lround(c[k] * 255)));
      }
    }
  }
  PatternTexture t;
  t.texture = Texture(kSide, kSide, std::move(rgb), "painted");
  return t;
}

const Eigen::Vector3d kRed(0.9, 0.1, 0.1), kBlue(0.1, 0.2, 0.9);

/// Mean colour of the disc of radius `r` px around (`cx`, `cy`).
Eigen::Vector3d mean_color(const RgbImage& image, double cx, double cy, double r)
{
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int y = static_cast<int>(cy - r); y <= static_cast<int>(cy + r); ++y) {
    for (int x = static_cast<int>(cx - r); x <= static_cast<int>(cx + r); ++x) {
      if (std::hypot(x - cx, y - cy) <= r) {
        sum += image.at(x, y);
        ++n;
      }
    }
  }
  return sum / n;
}

/// Is `c` clearly more red than blue (or the other way round)?
bool reddish(const Eigen::Vector3d& c)
{
  return c.x() > c.z() + 0.25;
}
bool bluish(const Eigen::Vector3d& c)
{
  return c.z() > c.x() + 0.25;
}

/// Mean absolute difference of a render of the formed sheet and one of the target over the pixels
/// where the target shows the model (not the background, where the formed row shows the sheet on the bed).
double difference(const RgbImage& formed, const RgbImage& target)
{
  const Eigen::Vector3d background = target.at(0, 0);
  double sum = 0.0;
  int n = 0;
  for (int y = 0; y < target.height; ++y) {
    for (int x = 0; x < target.width; ++x) {
      if ((target.at(x, y) - background).cwiseAbs().maxCoeff() > 0.02) {
        sum += (formed.at(x, y) - target.at(x, y)).cwiseAbs().mean();
        ++n;
      }
    }
  }
  return n > 0 ? sum / n : 1.0;
}

Pattern pattern_for(const FormedSheet& f, const Mold& mold, const PatternTexture& texture)
{
  const testing::BruteForceMold target(mold.vertices_mm, mold.faces);
  PatternOptions options;
  options.dpi = 60;
  return compute_pattern(f, mold, target, texture, options);
}

TEST(Preview, RedTopBlueSideConeIsRedInTheMiddleAndBlueOnTheRing)
{
  const Mold cone = testing::truncated_cone_mold(kR0, kR1, kHeight, 48);
  const testing::BruteForceMold target(cone.vertices_mm, cone.faces);
  const FormedSheet f = draped_on_cone();
  // UV radius kR1 / kR0 / 2 is the top's rim: red inside, blue on the side.
  const PatternTexture texture = painted(
      [](double u, double v) { return std::hypot(u - 0.5, v - 0.5) < 0.5 * kR1 / kR0 ? kRed : kBlue; });
  const Pattern p = pattern_for(f, cone, texture);
  const PreviewViews views = render_preview(f, p, cone, texture, target, 240);
  ASSERT_EQ(views.formed.size(), 3u);
  const RgbImage& top = views.formed[0];
  const double c = top.width / 2.0;
  const double ring = 0.5 * (kR0 + kR1) * views.px_per_mm;  // the side's middle, seen from above
  for (const RgbImage* image : {&views.formed[0], &views.target[0]}) {
    EXPECT_TRUE(reddish(mean_color(*image, c, c, 0.5 * kR1 * views.px_per_mm)))
        << mean_color(*image, c, c, 3).transpose();
    for (double angle = 0; angle < 6.2; angle += 1.0) {
      const Eigen::Vector3d side =
          mean_color(*image, c + ring * std::cos(angle), c + ring * std::sin(angle), 0.1 * ring);
      EXPECT_TRUE(bluish(side)) << "angle " << angle << ": " << side.transpose();
    }
  }
  for (std::size_t v = 0; v < views.views.size(); ++v) {
    EXPECT_LT(difference(views.formed[v], views.target[v]), 0.05) << views.views[v].name;
  }
  EXPECT_LT(views.seconds, 5.0);
  const fs::path png = fs::path(THERMOFORM_BINARY_DIR) / "preview_test.png";
  write_preview_png(png.string(), views, "cone");
  EXPECT_GT(fs::file_size(png), 10000u);
}

TEST(Preview, AMirroredPatternDoesNotMatchTheTarget)
{
  const Mold cone = testing::truncated_cone_mold(kR0, kR1, kHeight, 48);
  const testing::BruteForceMold target(cone.vertices_mm, cone.faces);
  const FormedSheet f = draped_on_cone();
  const PatternTexture texture = painted([](double u, double) { return u < 0.5 ? kRed : kBlue; });
  const Pattern right = pattern_for(f, cone, texture);
  Pattern mirrored = right;
  for (int y = 0; y < right.height_px; ++y) {
    for (int x = 0; x < right.width_px; ++x) {
      const std::size_t to = static_cast<std::size_t>(y) * right.width_px + x;
      const std::size_t from = static_cast<std::size_t>(y) * right.width_px + (right.width_px - 1 - x);
      mirrored.covered[to] = right.covered[from];
      mirrored.area_ratio[to] = right.area_ratio[from];
      std::copy_n(right.cmyk.begin() + static_cast<std::ptrdiff_t>(4 * from), 4,
                  mirrored.cmyk.begin() + static_cast<std::ptrdiff_t>(4 * to));
    }
  }
  const PreviewViews good = render_preview(f, right, cone, texture, target, 160);
  const PreviewViews bad = render_preview(f, mirrored, cone, texture, target, 160);
  for (std::size_t v = 0; v < good.views.size(); ++v) {
    const double ok = difference(good.formed[v], good.target[v]);
    const double wrong = difference(bad.formed[v], bad.target[v]);
    EXPECT_LT(ok, 0.05) << good.views[v].name;
    EXPECT_GT(wrong, 3 * ok + 0.03) << good.views[v].name;
  }
}

}  // namespace
}  // namespace thermoform::sim
