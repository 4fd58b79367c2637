#include "pattern/pattern.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "thermoform/sim/errors.hpp"

#include "distance/closest_on_triangle.hpp"
#include "parallel/parallel_for.hpp"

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
    result.texture = mold.texture_bytes.empty() ? load_texture(mold.texture_path)
                                                : decode_texture(mold.texture_bytes, mold.texture_path);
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

/// The mold's faces binned in a uniform grid, so that a sheet triangle can
/// list the few faces that can be within `reach` of any of its points.
class FaceGrid {
 public:
  struct Face {
    Eigen::Vector3d a, b, c, low, high;
  };

  FaceGrid(const Mold& mold, double reach_mm) : reach_(reach_mm)
  {
    const auto count = mold.faces.rows();
    faces_.resize(static_cast<std::size_t>(count));
    double edge_sum = 0.0;
    for (Eigen::Index f = 0; f < count; ++f) {
      Face& face = faces_[static_cast<std::size_t>(f)];
      face.a = mold.vertices_mm.row(mold.faces(f, 0)).transpose();
      face.b = mold.vertices_mm.row(mold.faces(f, 1)).transpose();
      face.c = mold.vertices_mm.row(mold.faces(f, 2)).transpose();
      face.low = face.a.cwiseMin(face.b).cwiseMin(face.c);
      face.high = face.a.cwiseMax(face.b).cwiseMax(face.c);
      edge_sum += (face.high - face.low).norm();
    }
    if (count == 0) {
      return;
    }
    low_ = mold.vertices_mm.colwise().minCoeff().transpose();
    const Eigen::Vector3d high = mold.vertices_mm.colwise().maxCoeff().transpose();
    // Cells about the size of a face (at least the reach), at most about 2^18 of them.
    const Eigen::Vector3d extent = (high - low_).cwiseMax(1e-6);
    const double volume_cell = std::cbrt(extent.prod() / 262144.0);
    cell_mm_ =
        std::max({edge_sum / static_cast<double>(count), reach_mm, volume_cell, extent.maxCoeff() / 256.0});
    std::size_t cell_count = 1;
    for (int k = 0; k < 3; ++k) {
      cells_[static_cast<std::size_t>(k)] =
          std::max(1, static_cast<int>(std::ceil(extent[k] / cell_mm_)) + 1);
      cell_count *= static_cast<std::size_t>(cells_[static_cast<std::size_t>(k)]);
    }
    // Compressed rows: count the faces per cell, then fill.
    first_.assign(cell_count + 1, 0);
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<int> fill;
      if (pass == 1) {
        for (std::size_t k = 0; k < cell_count; ++k) {
          first_[k + 1] += first_[k];
        }
        members_.resize(static_cast<std::size_t>(first_[cell_count]));
        fill.assign(first_.begin(), first_.end() - 1);
      }
      for (std::size_t f = 0; f < faces_.size(); ++f) {
        const auto lo = cell_of(faces_[f].low), hi = cell_of(faces_[f].high);
        for (int z = lo[2]; z <= hi[2]; ++z) {
          for (int y = lo[1]; y <= hi[1]; ++y) {
            for (int x = lo[0]; x <= hi[0]; ++x) {
              const std::size_t cell = index(x, y, z);
              if (pass == 0) {
                ++first_[cell + 1];
              } else {
                members_[static_cast<std::size_t>(fill[cell]++)] = static_cast<int>(f);
              }
            }
          }
        }
      }
    }
  }

  [[nodiscard]] const Face& face(int f) const { return faces_[static_cast<std::size_t>(f)]; }
  [[nodiscard]] std::size_t size() const { return faces_.size(); }

  /// Faces whose bounding box meets [low - reach, high + reach], each once, in
  /// `out` (cleared first); `seen` holds one stamp per face, `stamp` is new per call.
  void faces_near(const Eigen::Vector3d& low, const Eigen::Vector3d& high, std::vector<int>& out,
                  std::vector<int>& seen, int stamp) const
  {
    out.clear();
    if (faces_.empty()) {
      return;
    }
    const Eigen::Vector3d lo_box = low.array() - reach_, hi_box = high.array() + reach_;
    const auto lo = cell_of(lo_box), hi = cell_of(hi_box);
    for (int z = lo[2]; z <= hi[2]; ++z) {
      for (int y = lo[1]; y <= hi[1]; ++y) {
        for (int x = lo[0]; x <= hi[0]; ++x) {
          const std::size_t cell = index(x, y, z);
          for (int m = first_[cell]; m < first_[cell + 1]; ++m) {
            const int f = members_[static_cast<std::size_t>(m)];
            if (seen[static_cast<std::size_t>(f)] == stamp) {
              continue;
            }
            seen[static_cast<std::size_t>(f)] = stamp;
            const Face& face = faces_[static_cast<std::size_t>(f)];
            if ((face.low.array() <= hi_box.array()).all() && (face.high.array() >= lo_box.array()).all()) {
              out.push_back(f);
            }
          }
        }
      }
    }
  }

 private:
  std::array<int, 3> cell_of(const Eigen::Vector3d& p) const
  {
    std::array<int, 3> c{};
    for (int k = 0; k < 3; ++k) {
      const double cell = std::floor((p[k] - low_[k]) / cell_mm_);
      c[static_cast<std::size_t>(k)] = static_cast<int>(
          std::clamp(cell, 0.0, static_cast<double>(cells_[static_cast<std::size_t>(k)] - 1)));
    }
    return c;
  }
  std::size_t index(int x, int y, int z) const
  {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(cells_[1]) + static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(cells_[0]) +
           static_cast<std::size_t>(x);
  }

  double reach_ = 1.0;
  double cell_mm_ = 1.0;
  Eigen::Vector3d low_ = Eigen::Vector3d::Zero();
  std::array<int, 3> cells_{1, 1, 1};
  std::vector<Face> faces_;
  std::vector<int> first_;    // per cell, its first entry in members_ (one more at the end)
  std::vector<int> members_;  // face indices, cell by cell
};

/// Distance from p to the box [low, high] (0 inside): a lower bound of the
/// distance to anything inside it.
double box_distance_squared(const Eigen::Vector3d& p, const Eigen::Vector3d& low, const Eigen::Vector3d& high)
{
  return (low - p).cwiseMax(p - high).cwiseMax(0.0).squaredNorm();
}

}  // namespace

Pattern compute_pattern(const FormedSheet& formed, const Mold& mold, const CollisionTarget& target,
                        const PatternTexture& texture, const PatternOptions& options)
{
  if (!(options.dpi >= 10.0 && options.dpi <= 2400.0)) {
    throw InputError(fmt::format("--dpi: must be in [10, 2400], got {}", options.dpi));
  }
  if (options.max_passes < 1) {
    throw InputError(fmt::format("max_passes: must be >= 1, got {}", options.max_passes));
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
  p.triangle.assign(n, -1);
  p.cmyk.assign(4 * n, 0.0f);
  p.covered.assign(n, 0);
  p.area_ratio.assign(n, 0.0f);
  p.target_rgb.assign(3 * n, 0);
  p.max_passes = options.max_passes;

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
  const double reach_mm = options.max_distance_mm;
  // A pixel is only colored if its nearest surface point is a mold face within
  // max_distance_mm; such a face lies in the formed triangle's box grown by
  // that distance, so each triangle searches only the faces the grid lists
  // there: the same nearest face as a whole-mold query, without the tree.
  const FaceGrid grid(mold, reach_mm);
  const double pitch = p.pixel_mm();
  auto to_px = [&](Eigen::Index v) {
    return Eigen::Vector2d((sheet.rest_mm(v, 0) - p.x_min_mm) / pitch - 0.5,
                           (p.y_max_mm - sheet.rest_mm(v, 1)) / pitch - 0.5);
  };
  std::atomic<int> wrapped_total{0};
  // Past this many candidate faces for one sheet triangle the per-pixel scan costs more than a tree query.
  constexpr std::size_t kMaxCandidates = 384;
  // Rows are cut into one band per thread; each band visits the triangles in
  // index order, so a pixel on a shared edge gets the same triangle as in one thread.
  auto band = [&](int row_begin, int row_end, int /*piece*/) {
    int wrapped_here = 0;
    std::vector<int> candidates;
    std::vector<int> seen(grid.size(), -1);
    for (Eigen::Index t = 0; t < n_tris; ++t) {
      const Eigen::Vector2d a = to_px(sheet.triangles(t, 0));
      const Eigen::Vector2d b = to_px(sheet.triangles(t, 1));
      const Eigen::Vector2d c = to_px(sheet.triangles(t, 2));
      const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
      if (std::abs(area) < 1e-12) {
        continue;
      }
      const int y0 = std::max(row_begin, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
      const int y1 = std::min(row_end - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
      if (y0 > y1) {
        continue;
      }
      const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
      const int x1 = std::min(p.width_px - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
      const float ratio = static_cast<float>(has_ratio ? formed.area_ratio[t] : 1.0);
      const Eigen::Vector3d f0 = formed.positions_mm.row(sheet.triangles(t, 0)).transpose();
      const Eigen::Vector3d f1 = formed.positions_mm.row(sheet.triangles(t, 1)).transpose();
      const Eigen::Vector3d f2 = formed.positions_mm.row(sheet.triangles(t, 2)).transpose();
      const bool use = usable[t] != 0;
      if (use) {
        grid.faces_near(f0.cwiseMin(f1).cwiseMin(f2), f0.cwiseMax(f1).cwiseMax(f2), candidates, seen,
                        static_cast<int>(t));
        // Nearest first, so the box bound below skips most of the rest.
        const Eigen::Vector3d centre = (f0 + f1 + f2) / 3.0;
        std::sort(candidates.begin(), candidates.end(), [&](int u, int v) {
          return box_distance_squared(centre, grid.face(u).low, grid.face(u).high) <
                 box_distance_squared(centre, grid.face(v).low, grid.face(v).high);
        });
      }
      int hint = -1;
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
          if (!(wa >= kEps && wb >= kEps && wc >= kEps)) {
            continue;
          }
          const std::size_t i = static_cast<std::size_t>(y) * p.width_px + x;
          // A later triangle sharing this pixel's edge overwrites it, as a sequential raster would.
          p.triangle[i] = static_cast<int>(t);
          p.area_ratio[i] = ratio;
          p.covered[i] = 0;
          std::fill_n(p.cmyk.begin() + static_cast<std::ptrdiff_t>(4 * i), 4, 0.0f);
          if (!use || candidates.empty()) {
            continue;
          }
          // The weights in float, as the stored raster had them, so the formed point is the same.
          const Eigen::Vector3d formed_mm = static_cast<double>(static_cast<float>(wa)) * f0 +
                                            static_cast<double>(static_cast<float>(wb)) * f1 +
                                            static_cast<double>(static_cast<float>(wc)) * f2;
          SurfaceSample s;
          if (candidates.size() > kMaxCandidates) {
            // A mold much finer than the sheet: the tree, warm-started from the neighbouring pixel, wins.
            s = target.nearest_from(formed_mm, hint);
            hint = s.mold_face;
          } else {
            double best = std::numeric_limits<double>::infinity();
            int best_face = -1;
            Eigen::Vector3d best_point = Eigen::Vector3d::Zero();
            auto consider = [&](int f) {
              const FaceGrid::Face& face = grid.face(f);
              const Eigen::Vector3d point =
                  detail::closest_on_triangle(formed_mm, face.a, face.b, face.c).point;
              const double d = (point - formed_mm).squaredNorm();
              if (d < best || (d == best && f < best_face)) {
                best = d;
                best_face = f;
                best_point = point;
              }
            };
            // The neighbouring pixel's face first: usually the answer, it sets a tight bound.
            if (hint >= 0) {
              consider(hint);
            }
            for (int f : candidates) {
              if (f != hint && box_distance_squared(formed_mm, grid.face(f).low, grid.face(f).high) <= best) {
                consider(f);
              }
            }
            const double distance = std::sqrt(best);
            if (best_face < 0 || distance > reach_mm) {
              continue;  // nothing of the mold within reach: bed or far, blank either way
            }
            hint = best_face;
            if (formed_mm.z() < distance) {
              // The bed might be nearer, depending on which side of the mold the point is: ask the target.
              s = target.nearest(formed_mm);
            } else {
              s.mold_face = best_face;
              s.closest_point_mm = best_point;
              s.signed_distance_mm = distance;
            }
          }
          if (s.mold_face < 0 || (closing >= 0 && s.mold_face >= closing) ||
              std::abs(s.signed_distance_mm) > options.max_distance_mm) {
            continue;
          }
          bool wrapped = false;
          const Eigen::Vector2d uv = mold_uv(mold, s.mold_face, s.closest_point_mm, texture);
          const Eigen::Vector3d rgb = texture.texture.sample(uv, &wrapped);
          wrapped_here += wrapped ? 1 : 0;
          for (int k = 0; k < 3; ++k) {
            p.target_rgb[3 * i + k] =
                static_cast<std::uint8_t>(std::lround(std::clamp(rgb[k], 0.0, 1.0) * 255.0));
          }
          const std::array<double, 4> cmyk = rgb_to_cmyk(rgb);
          const double scale = options.compensate ? ratio : 1.0;
          for (int k = 0; k < 4; ++k) {
            p.cmyk[4 * i + k] = static_cast<float>(cmyk[k] * scale);
          }
          p.covered[i] = 1;
        }
      }
    }
    wrapped_total += wrapped_here;
  };
  parallel_for(p.height_px, std::max(1, options.threads), band);
  p.wrapped_pixels = wrapped_total.load();
  if (p.wrapped_pixels > 0) {
    p.warnings.push_back(
        fmt::format("{}: {} pattern pixels had texture coordinates outside [0, 1]; wrapped (repeat)",
                    texture.texture.source(), p.wrapped_pixels));
  }
  const float max_density = p.cmyk.empty() ? 0.0f : *std::max_element(p.cmyk.begin(), p.cmyk.end());
  const auto cap = static_cast<float>(options.max_passes);
  if (max_density > cap) {
    float max_ratio = 0.0f;
    for (std::size_t i = 0; i < n; ++i) {
      bool over = false;
      for (int k = 0; k < 4; ++k) {
        over = over || p.cmyk[4 * i + k] > cap;
        p.cmyk[4 * i + k] = std::min(p.cmyk[4 * i + k], cap);
      }
      if (over) {
        ++p.clamped_pixels;
        max_ratio = std::max(max_ratio, p.area_ratio[i]);
      }
    }
    p.warnings.push_back(
        fmt::format("{} pattern pixels need more than {} print passes (area ratio A'/A up to "
                    "{:.3g}, a sheet stretched beyond what ink can make up for); clamped to {}",
                    p.clamped_pixels, options.max_passes, max_ratio, options.max_passes));
  }
  p.passes = std::max(1, static_cast<int>(std::ceil(std::min(max_density, cap) - 1e-4f)));
  return p;
}

}  // namespace thermoform::sim
