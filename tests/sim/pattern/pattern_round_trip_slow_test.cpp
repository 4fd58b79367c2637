// The pattern round trip through the real simulation (issue 4): plan the
// paper's truncated cone with a grid texture, read pattern.png and
// sheet_formed.ply back from the output folder, detect the grid-line pixels,
// map each one from the image through the formed sheet onto the mold and
// measure, in mm on the model, how far its mold point is from the nearest
// grid line of the texture. Nothing of compute_pattern() is reused: the
// image geometry comes from the PNG's size and pHYs, the sheet from the PLY,
// point location and the UVs are recomputed here.
#include <png.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "thermoform/sim/plan.hpp"

#include "distance/mold_distance.hpp"
#include "mesh/mold_loader.hpp"
#include "mesh/mold_shapes.hpp"
#include "support/mold_test_meshes.hpp"
#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

struct Image {
  int width = 0;
  int height = 0;
  double dpi = 0.0;
  std::vector<std::uint8_t> rgb;
};

Image read_png(const fs::path& path)
{
  Image image;
  png_image decoded{};
  decoded.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&decoded, path.c_str()) == 0) {
    ADD_FAILURE() << path << ": not a readable PNG";
    return image;
  }
  decoded.format = PNG_FORMAT_RGB;
  image.width = static_cast<int>(decoded.width);
  image.height = static_cast<int>(decoded.height);
  image.rgb.resize(PNG_IMAGE_SIZE(decoded));
  if (png_image_finish_read(&decoded, nullptr, image.rgb.data(), 0, nullptr) == 0) {
    ADD_FAILURE() << path << ": " << decoded.message;
    return Image{};
  }
  // pHYs (the simplified API does not report it): walk the chunks.
  std::ifstream in(path, std::ios::binary);
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto be32 = [&](std::size_t at) {
    return (static_cast<std::uint32_t>(bytes[at]) << 24) | (static_cast<std::uint32_t>(bytes[at + 1]) << 16) |
           (static_cast<std::uint32_t>(bytes[at + 2]) << 8) | bytes[at + 3];
  };
  for (std::size_t at = 8; at + 12 <= bytes.size();) {
    const std::uint32_t length = be32(at);
    const std::string type(bytes.begin() + static_cast<std::ptrdiff_t>(at + 4),
                           bytes.begin() + static_cast<std::ptrdiff_t>(at + 8));
    if (type == "pHYs" && length == 9 && bytes[at + 16] == 1) {
      image.dpi = be32(at + 8) * 0.0254;  // pixels per metre
    }
    at += 12 + length;
  }
  return image;
}

struct PlySheet {
  std::vector<Eigen::Vector3d> formed;
  std::vector<Eigen::Vector2d> rest;
  std::vector<bool> attached;
  std::vector<std::array<int, 3>> triangles;
};

PlySheet read_formed_ply(const fs::path& path)
{
  PlySheet s;
  std::ifstream in(path);
  std::string line;
  std::size_t vertices = 0, faces = 0;
  while (std::getline(in, line) && line != "end_header") {
    std::istringstream words(line);
    std::string a, b;
    words >> a >> b;
    if (a == "element" && b == "vertex") {
      words >> vertices;
    } else if (a == "element" && b == "face") {
      words >> faces;
    }
  }
  for (std::size_t v = 0; v < vertices; ++v) {
    double x, y, z, rx, ry;
    int attached, step;
    in >> x >> y >> z >> rx >> ry >> attached >> step;
    s.formed.emplace_back(x, y, z);
    s.rest.emplace_back(rx, ry);
    s.attached.push_back(attached != 0);
  }
  for (std::size_t f = 0; f < faces; ++f) {
    int n, a, b, c;
    double ratio, thickness;
    in >> n >> a >> b >> c >> ratio >> thickness;
    s.triangles.push_back({a, b, c});
  }
  EXPECT_TRUE(in.good()) << path << ": truncated";
  return s;
}

/// Rest triangles binned by their x-y boxes, for point location.
class RestTriangles {
 public:
  explicit RestTriangles(const PlySheet& sheet, double cell_mm = 1.0) : sheet_(sheet), cell_mm_(cell_mm)
  {
    low_ = Eigen::Vector2d::Constant(1e300);
    Eigen::Vector2d high = Eigen::Vector2d::Constant(-1e300);
    for (const Eigen::Vector2d& p : sheet.rest) {
      low_ = low_.cwiseMin(p);
      high = high.cwiseMax(p);
    }
    nx_ = static_cast<int>((high.x() - low_.x()) / cell_mm_) + 1;
    ny_ = static_cast<int>((high.y() - low_.y()) / cell_mm_) + 1;
    cells_.resize(static_cast<std::size_t>(nx_) * ny_);
    for (std::size_t t = 0; t < sheet.triangles.size(); ++t) {
      Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = Eigen::Vector2d::Constant(-1e300);
      for (int k : sheet.triangles[t]) {
        lo = lo.cwiseMin(sheet.rest[static_cast<std::size_t>(k)]);
        hi = hi.cwiseMax(sheet.rest[static_cast<std::size_t>(k)]);
      }
      for (int y = cell_y(lo.y()); y <= cell_y(hi.y()); ++y) {
        for (int x = cell_x(lo.x()); x <= cell_x(hi.x()); ++x) {
          cells_[static_cast<std::size_t>(y) * nx_ + x].push_back(static_cast<int>(t));
        }
      }
    }
  }

  /// The triangle containing `q` and its barycentric weights, or -1.
  int locate(const Eigen::Vector2d& q, Eigen::Vector3d& weights) const
  {
    for (int t : cells_[static_cast<std::size_t>(cell_y(q.y())) * nx_ + cell_x(q.x())]) {
      const auto& tri = sheet_.triangles[static_cast<std::size_t>(t)];
      weights = testing::barycentric(q, sheet_.rest[static_cast<std::size_t>(tri[0])],
                                     sheet_.rest[static_cast<std::size_t>(tri[1])],
                                     sheet_.rest[static_cast<std::size_t>(tri[2])]);
      if (weights.minCoeff() >= -1e-9) {
        return t;
      }
    }
    return -1;
  }

 private:
  int cell_x(double x) const { return std::clamp(static_cast<int>((x - low_.x()) / cell_mm_), 0, nx_ - 1); }
  int cell_y(double y) const { return std::clamp(static_cast<int>((y - low_.y()) / cell_mm_), 0, ny_ - 1); }

  const PlySheet& sheet_;
  double cell_mm_;
  Eigen::Vector2d low_;
  int nx_ = 1, ny_ = 1;
  std::vector<std::vector<int>> cells_;
};

/// Distance in texture units from `t` to the nearest line at offset + k / cells.
double line_distance(double t, double offset, int cells)
{
  const double s = (t - offset) * cells;
  return std::abs(s - std::round(s)) / cells;
}

struct RoundTrip {
  int dark_pixels = 0;
  int mapped = 0;
  double mean_error_mm = 0.0;
  double dpi = 0.0;
};

/// Plans `model` with `texture`, then maps pattern.png's grid pixels back.
/// Grid lines sit at u = u_offset + k / cells and v = v_offset + k / cells of
/// the planar UV (x, y - footprint corner) / footprint side.
RoundTrip round_trip(const fs::path& model, const PlanOptions& texture, const fs::path& out, double u_offset,
                     double v_offset, int cells)
{
  PlanRequest request;
  request.model_path = model;
  request.config_dir = fs::path(THERMOFORM_SOURCE_DIR) / "config";
  request.out_dir = out;
  request.options = texture;
  request.options.max_triangle_area_mm2 = 4.0;
  request.options.vents = false;
  const PlanReport report = run_plan(request);

  RoundTrip r;
  const Image image = read_png(out / "pattern.png");
  const PlySheet sheet = read_formed_ply(out / "sheet_formed.ply");
  EXPECT_GT(image.width, 0);
  EXPECT_FALSE(sheet.triangles.empty());
  if (image.width == 0 || sheet.triangles.empty()) {
    return r;
  }
  r.dpi = image.dpi;
  const RestTriangles locate(sheet);
  // The image covers the sheet's rest rectangle, top-left pixel at (x min, y max).
  Eigen::Vector2d low = Eigen::Vector2d::Constant(1e300), high = Eigen::Vector2d::Constant(-1e300);
  for (const Eigen::Vector2d& p : sheet.rest) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  const double pitch_mm = 25.4 / image.dpi;
  EXPECT_NEAR(image.width * pitch_mm, high.x() - low.x(), pitch_mm);
  EXPECT_NEAR(image.height * pitch_mm, high.y() - low.y(), pitch_mm);
  const MoldDistance mold(report.mold);
  const Eigen::Vector2d foot_low = report.mold.vertices_mm.leftCols<2>().colwise().minCoeff().transpose();
  const Eigen::Vector2d foot_high = report.mold.vertices_mm.leftCols<2>().colwise().maxCoeff().transpose();
  const double side_mm = (foot_high - foot_low).maxCoeff();
  double error_sum = 0.0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* px = &image.rgb[(static_cast<std::size_t>(y) * image.width + x) * 3];
      if (std::max({px[0], px[1], px[2]}) >= 96) {
        continue;  // not a grid line (the lines are black)
      }
      ++r.dark_pixels;
      const Eigen::Vector2d rest(low.x() + (x + 0.5) * pitch_mm, high.y() - (y + 0.5) * pitch_mm);
      Eigen::Vector3d w;
      const int t = locate.locate(rest, w);
      if (t < 0) {
        continue;
      }
      const auto& tri = sheet.triangles[static_cast<std::size_t>(t)];
      Eigen::Vector3d formed = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        formed += w[k] * sheet.formed[static_cast<std::size_t>(tri[static_cast<std::size_t>(k)])];
      }
      const SurfaceSample s = mold.nearest(formed);
      if (s.mold_face < 0 || std::abs(s.signed_distance_mm) > 1.0) {
        continue;  // the pattern left such pixels blank; a dark one here is an error of its own
      }
      ++r.mapped;
      const Eigen::Vector2d uv = (s.closest_point_mm.head<2>() - foot_low) / side_mm;
      // Planar UV: a line u = const is the plane x = const; on a surface with unit normal n the
      // distance along the surface to it is the in-plane distance / |grad_surface x| = / sqrt(1 - n_x^2).
      const Eigen::Vector3d n = s.normal.normalized();
      const double along_x = std::max(0.2, std::sqrt(std::max(0.0, 1.0 - n.x() * n.x())));
      const double along_y = std::max(0.2, std::sqrt(std::max(0.0, 1.0 - n.y() * n.y())));
      const double to_u_line = line_distance(uv.x(), u_offset, cells) * side_mm / along_x;
      const double to_v_line = line_distance(uv.y(), v_offset, cells) * side_mm / along_y;
      error_sum += std::min(to_u_line, to_v_line);
    }
  }
  r.mean_error_mm = r.mapped > 0 ? error_sum / r.mapped : 1e9;
  std::printf("round trip: %d grid pixels, %d on the mold, mean distance to the nearest grid line %.3f mm\n",
              r.dark_pixels, r.mapped, r.mean_error_mm);
  return r;
}

Mold paper_cone()
{
  return make_truncated_cone(30.0, 10.0, 20.0, 128);
}

TEST(PatternRoundTrip, GridTextureOnTheTruncatedCone)
{
  const test_meshes::TempDir dir;
  const fs::path model = dir.path() / "cone.stl";
  write_stl(paper_cone(), model, false);
  PlanOptions grid;
  grid.grid_texture = true;  // --grid-texture: 10 cells, lines on the cell borders, projected from above
  const RoundTrip r = round_trip(model, grid, dir.path() / "out", 0.0, 0.0, 10);
  EXPECT_NEAR(r.dpi, 300.0, 0.5);
  EXPECT_GT(r.mapped, 5000);
  EXPECT_GT(r.mapped, 0.9 * r.dark_pixels) << "grid pixels printed where the sheet does not meet the mold";
  EXPECT_LT(r.mean_error_mm, 0.5);
}

// The calibration grid and the cone are both mirror-symmetric about the
// image centre, so a flipped or mirrored pattern would pass the test above.
// Here the cone carries its own UVs (the same planar projection, written into
// an OBJ) and a texture whose lines are offset from the cell borders
// (u = 0.07 + k / 10, v = 0.03 + k / 10): a mirror in x or y puts them 1.6 mm
// (u) or 0.8 mm (v) off on the top face.
TEST(PatternRoundTrip, AsymmetricGridTextureThroughModelUvs)
{
  const test_meshes::TempDir dir;
  const Mold cone = paper_cone();
  const Eigen::Vector2d low = cone.vertices_mm.leftCols<2>().colwise().minCoeff().transpose();
  const double side = (cone.vertices_mm.leftCols<2>().colwise().maxCoeff().transpose() - low).maxCoeff();
  std::ostringstream obj;
  obj.precision(17);
  for (Eigen::Index v = 0; v < cone.vertices_mm.rows(); ++v) {
    obj << "v " << cone.vertices_mm(v, 0) << ' ' << cone.vertices_mm(v, 1) << ' ' << cone.vertices_mm(v, 2)
        << '\n';
    obj << "vt " << (cone.vertices_mm(v, 0) - low.x()) / side << ' '
        << (cone.vertices_mm(v, 1) - low.y()) / side << '\n';
  }
  for (Eigen::Index f = 0; f < cone.faces.rows(); ++f) {
    obj << 'f';
    for (int k = 0; k < 3; ++k) {
      obj << ' ' << cone.faces(f, k) + 1 << '/' << cone.faces(f, k) + 1;
    }
    obj << '\n';
  }
  const fs::path model = dir.write("cone.obj", obj.str());
  // The texture: v = 0 is the image's bottom row.
  constexpr int kPixels = 1000, kCells = 10;
  constexpr double kU = 0.07, kV = 0.03, kHalfLine = 0.08 / kCells / 2;
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(kPixels) * kPixels * 3, 255);
  for (int y = 0; y < kPixels; ++y) {
    for (int x = 0; x < kPixels; ++x) {
      const double u = (x + 0.5) / kPixels, v = 1.0 - (y + 0.5) / kPixels;
      if (line_distance(u, kU, kCells) < kHalfLine || line_distance(v, kV, kCells) < kHalfLine) {
        std::fill_n(
            rgb.begin() + static_cast<std::ptrdiff_t>((static_cast<std::size_t>(y) * kPixels + x) * 3), 3, 0);
      }
    }
  }
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = kPixels;
  image.height = kPixels;
  image.format = PNG_FORMAT_RGB;
  const fs::path texture_path = dir.path() / "grid.png";
  ASSERT_NE(png_image_write_to_file(&image, texture_path.c_str(), 0, rgb.data(), 0, nullptr), 0);
  PlanOptions texture;
  texture.texture = texture_path.string();
  const RoundTrip r = round_trip(model, texture, dir.path() / "out", kU, kV, kCells);
  EXPECT_GT(r.mapped, 5000);
  EXPECT_GT(r.mapped, 0.9 * r.dark_pixels);
  EXPECT_LT(r.mean_error_mm, 0.5);
}

}  // namespace
}  // namespace thermoform::sim
