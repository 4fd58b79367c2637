#include "thermoform/sim/pattern.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "thermoform/sim/errors.hpp"

namespace thermoform::sim {

float Pattern::pass_density(std::size_t pixel, int c, int pass) const
{
  const float d = cmyk[4 * pixel + c] - static_cast<float>(pass - 1);
  return std::clamp(d, 0.0f, 1.0f);
}

std::array<double, 4> rgb_to_cmyk(const Eigen::Vector3d& rgb)
{
  const Eigen::Vector3d c = rgb.cwiseMax(0.0).cwiseMin(1.0);
  const double k = 1.0 - c.maxCoeff();
  if (k >= 1.0 - 1e-12) {
    return {0.0, 0.0, 0.0, 1.0};
  }
  return {(1 - c.x() - k) / (1 - k), (1 - c.y() - k) / (1 - k), (1 - c.z() - k) / (1 - k), k};
}

Eigen::Vector3d cmyk_to_rgb(const std::array<double, 4>& cmyk)
{
  const double k = std::clamp(cmyk[3], 0.0, 1.0);
  Eigen::Vector3d rgb;
  for (int i = 0; i < 3; ++i) {
    rgb[i] = (1 - std::clamp(cmyk[i], 0.0, 1.0)) * (1 - k);
  }
  return rgb;
}

PatternTexture choose_pattern_texture(const Mold& mold, const TextureRequest& request)
{
  PatternTexture result;
  const bool has_uv = mold.corner_uv.rows() == 3 * mold.faces.rows() && mold.faces.rows() > 0;
  const std::string model = mold.source_path.empty() ? std::string("model") : mold.source_path;
  if (mold.vertices_mm.rows() > 0) {
    const Eigen::Vector2d lo = mold.vertices_mm.leftCols<2>().colwise().minCoeff().transpose();
    const Eigen::Vector2d hi = mold.vertices_mm.leftCols<2>().colwise().maxCoeff().transpose();
    result.planar_origin_mm = lo;
    result.planar_side_mm = std::max({hi.x() - lo.x(), hi.y() - lo.y(), 1e-9});
  }
  if (request.grid) {
    result.texture = grid_texture();
    if (!has_uv) {
      result.planar_uv = true;
      result.notes.push_back(fmt::format(
          "{}: no texture coordinates; the grid is projected from above over the {:.1f} mm footprint square",
          model, result.planar_side_mm));
    }
    return result;
  }
  auto need_uv = [&](const std::string& texture) {
    if (!has_uv) {
      throw InputError(
          fmt::format("{}: has no texture coordinates, so texture {} cannot be mapped "
                      "(use --color or --grid-texture)",
                      model, texture));
    }
  };
  if (!request.texture_path.empty()) {
    need_uv(request.texture_path);
    result.texture = load_texture(request.texture_path);
    return result;
  }
  if (request.color) {
    result.texture = solid_texture(*request.color);
    result.planar_uv = !has_uv;
    return result;
  }
  if (!mold.texture_path.empty()) {
    need_uv(mold.texture_path);
    result.texture = load_texture(mold.texture_path);
    return result;
  }
  result.texture = solid_texture(request.default_color);
  result.planar_uv = !has_uv;
  result.notes.push_back(
      fmt::format("{}: no texture; the pattern is one solid color (set it with --color)", model));
  return result;
}

Eigen::Vector2d mold_uv(const Mold& mold, int face, const Eigen::Vector3d& point_mm,
                        const PatternTexture& texture)
{
  if (texture.planar_uv) {
    return (point_mm.head<2>() - texture.planar_origin_mm) / texture.planar_side_mm;
  }
  const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(face, 0)).transpose();
  const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(face, 1)).transpose();
  const Eigen::Vector3d c = mold.vertices_mm.row(mold.faces(face, 2)).transpose();
  // Barycentric weights of the point's projection onto the face plane.
  const Eigen::Vector3d e0 = b - a, e1 = c - a, ep = point_mm - a;
  const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1);
  const double d20 = ep.dot(e0), d21 = ep.dot(e1);
  const double denom = d00 * d11 - d01 * d01;
  double wb = 0.0, wc = 0.0;
  if (std::abs(denom) > 1e-300) {
    wb = (d11 * d20 - d01 * d21) / denom;
    wc = (d00 * d21 - d01 * d20) / denom;
  }
  const double wa = 1.0 - wb - wc;
  const auto row = static_cast<Eigen::Index>(3) * face;
  return wa * mold.corner_uv.row(row).transpose() + wb * mold.corner_uv.row(row + 1).transpose() +
         wc * mold.corner_uv.row(row + 2).transpose();
}

namespace {

struct Raster {
  std::vector<int> triangle;
  std::vector<Eigen::Vector3f> weights;
};

// Every pixel centre gets the rest triangle containing it: each triangle
// visits only the pixels of its bounding box.
Raster rasterize(const SheetMesh& sheet, const Pattern& p)
{
  Raster r;
  const std::size_t n = static_cast<std::size_t>(p.width_px) * p.height_px;
  r.triangle.assign(n, -1);
  r.weights.assign(n, Eigen::Vector3f::Zero());
  const double pitch = p.pixel_mm();
  // Pixel coordinates: column = (x - x_min) / pitch - 0.5, row = (y_max - y) / pitch - 0.5.
  auto to_px = [&](Eigen::Index v) {
    return Eigen::Vector2d((sheet.rest_mm(v, 0) - p.x_min_mm) / pitch - 0.5,
                           (p.y_max_mm - sheet.rest_mm(v, 1)) / pitch - 0.5);
  };
  for (Eigen::Index t = 0; t < sheet.triangles.rows(); ++t) {
    const Eigen::Vector2d a = to_px(sheet.triangles(t, 0));
    const Eigen::Vector2d b = to_px(sheet.triangles(t, 1));
    const Eigen::Vector2d c = to_px(sheet.triangles(t, 2));
    const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (std::abs(area) < 1e-12) {
      continue;
    }
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(p.width_px - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(p.height_px - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const Eigen::Vector2d q(x, y);
        auto edge = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v, const Eigen::Vector2d& w) {
          return (v - u).x() * (w - u).y() - (v - u).y() * (w - u).x();
        };
        const double wa = edge(b, c, q) / area;
        const double wb = edge(c, a, q) / area;
        const double wc = 1.0 - wa - wb;
        constexpr double kEps = -1e-9;
        if (wa >= kEps && wb >= kEps && wc >= kEps) {
          const std::size_t i = static_cast<std::size_t>(y) * p.width_px + x;
          r.triangle[i] = static_cast<int>(t);
          r.weights[i] =
              Eigen::Vector3f(static_cast<float>(wa), static_cast<float>(wb), static_cast<float>(wc));
        }
      }
    }
  }
  return r;
}

}  // namespace

Pattern compute_pattern(const FormedSheet& formed, const Mold& mold, const CollisionTarget& target,
                        const PatternTexture& texture, const PatternOptions& options)
{
  if (!(options.dpi >= 10.0 && options.dpi <= 2400.0)) {
    throw InputError(fmt::format("--dpi: must be in [10, 2400], got {}", options.dpi));
  }
  const SheetMesh& sheet = formed.sheet;
  Pattern p;
  p.dpi = options.dpi;
  const Eigen::Vector2d lo = sheet.rest_mm.colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = sheet.rest_mm.colwise().maxCoeff().transpose();
  p.x_min_mm = lo.x();
  p.y_max_mm = hi.y();
  p.width_px = static_cast<int>(std::lround((hi.x() - lo.x()) / p.pixel_mm()));
  p.height_px = static_cast<int>(std::lround((hi.y() - lo.y()) / p.pixel_mm()));
  const std::size_t n = static_cast<std::size_t>(p.width_px) * p.height_px;
  const Raster raster = rasterize(sheet, p);
  p.triangle = raster.triangle;
  p.cmyk.assign(4 * n, 0.0f);
  p.covered.assign(n, 0);
  p.area_ratio.assign(n, 0.0f);

  // Triangles that can land on the model: all three corners attached, and not
  // all three on the bed (their pixels would be blank; skipping them saves most
  // distance queries, as the model covers a small part of the sheet).
  const auto n_tris = sheet.triangles.rows();
  std::vector<char> on_bed(formed.positions_mm.rows(), 0);
  for (Eigen::Index v = 0; v < formed.positions_mm.rows(); ++v) {
    if (formed.attached_step[v] >= 0) {
      on_bed[v] = target.nearest(formed.positions_mm.row(v).transpose()).mold_face < 0 ? 1 : 0;
    }
  }
  std::vector<char> usable(n_tris, 0);
  for (Eigen::Index t = 0; t < n_tris; ++t) {
    const int a = sheet.triangles(t, 0), b = sheet.triangles(t, 1), c = sheet.triangles(t, 2);
    usable[t] = formed.attached_step[a] >= 0 && formed.attached_step[b] >= 0 &&
                formed.attached_step[c] >= 0 && !(on_bed[a] != 0 && on_bed[b] != 0 && on_bed[c] != 0);
  }
  const bool has_ratio = formed.area_ratio.size() == n_tris;
  const int closing = mold.closing_faces_begin;
  std::atomic<int> wrapped_total{0};
  auto work = [&](int first_row, int stride) {
    int wrapped_here = 0;
    for (int y = first_row; y < p.height_px; y += stride) {
      for (int x = 0; x < p.width_px; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * p.width_px + x;
        const int t = raster.triangle[i];
        if (t < 0) {
          continue;
        }
        const double ratio = has_ratio ? formed.area_ratio[t] : 1.0;
        p.area_ratio[i] = static_cast<float>(ratio);
        if (usable[t] == 0) {
          continue;
        }
        const Eigen::Vector3f& w = raster.weights[i];
        const Eigen::Vector3d formed_mm = w.x() * formed.positions_mm.row(sheet.triangles(t, 0)).transpose() +
                                          w.y() * formed.positions_mm.row(sheet.triangles(t, 1)).transpose() +
                                          w.z() * formed.positions_mm.row(sheet.triangles(t, 2)).transpose();
        const SurfaceSample s = target.nearest(formed_mm);
        if (s.mold_face < 0 || (closing >= 0 && s.mold_face >= closing) ||
            std::abs(s.signed_distance_mm) > options.max_distance_mm) {
          continue;
        }
        bool wrapped = false;
        const Eigen::Vector2d uv = mold_uv(mold, s.mold_face, s.closest_point_mm, texture);
        const Eigen::Vector3d rgb = texture.texture.sample(uv, &wrapped);
        wrapped_here += wrapped ? 1 : 0;
        const std::array<double, 4> c = rgb_to_cmyk(rgb);
        const double scale = options.compensate ? ratio : 1.0;
        for (int k = 0; k < 4; ++k) {
          p.cmyk[4 * i + k] = static_cast<float>(c[k] * scale);
        }
        p.covered[i] = 1;
      }
    }
    wrapped_total += wrapped_here;
  };
  const int threads = std::max(1, options.threads);
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) {
    pool.emplace_back(work, k, threads);
  }
  work(0, threads);
  for (std::thread& th : pool) {
    th.join();
  }
  p.wrapped_pixels = wrapped_total.load();
  if (p.wrapped_pixels > 0) {
    p.warnings.push_back(
        fmt::format("{}: {} pattern pixels had texture coordinates outside [0, 1]; wrapped (repeat)",
                    texture.texture.source(), p.wrapped_pixels));
  }
  const float max_density = p.cmyk.empty() ? 0.0f : *std::max_element(p.cmyk.begin(), p.cmyk.end());
  p.passes = std::max(1, static_cast<int>(std::ceil(max_density - 1e-4f)));
  return p;
}

}  // namespace thermoform::sim
