#include "preview/preview.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "figures/figure.hpp"
#include "gltf/formed_gltf.hpp"

namespace thermoform::sim {
namespace {

const Eigen::Vector3f kUnattachedTint(1.0f, 0.3f, 1.0f);
const Eigen::Vector3f kOnBedTint(0.72f, 0.72f, 0.72f);

/// The texture as an image of at most `max_side_px` on its longer side (every n-th texel).
RgbImage texture_image(const Texture& texture, int max_side_px)
{
  const int step = std::max(1, (std::max(texture.width(), texture.height()) + max_side_px - 1) / max_side_px);
  RgbImage image;
  image.width = std::max(1, texture.width() / step);
  image.height = std::max(1, texture.height() / step);
  image.rgb.reserve(static_cast<std::size_t>(image.width) * image.height * 3);
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const Eigen::Vector3d c = texture.texel(x * step, y * step);
      for (int k = 0; k < 3; ++k) {
        image.rgb.push_back(static_cast<std::uint8_t>(std::lround(std::clamp(c[k], 0.0, 1.0) * 255.0)));
      }
    }
  }
  return image;
}

/// The model's faces above the bed, one vertex per corner with the texture's UV (v flipped: the
/// texture's UV origin is bottom-left, the renderer's top-left).
RenderMesh target_mesh(const Mold& mold, const PatternTexture& texture)
{
  RenderMesh mesh;
  std::vector<Eigen::Index> kept;
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    if (mold.closing_faces_begin >= 0 && f >= mold.closing_faces_begin) {
      continue;
    }
    double top = 0.0;
    for (int k = 0; k < 3; ++k) {
      top = std::max(top, mold.vertices_mm(mold.faces(f, k), 2));
    }
    if (top >= 1e-6) {
      kept.push_back(f);
    }
  }
  const auto n = static_cast<Eigen::Index>(kept.size());
  mesh.vertices_mm.resize(3 * n, 3);
  mesh.triangles.resize(n, 3);
  mesh.uv.resize(3 * n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index f = kept[static_cast<std::size_t>(i)];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = mold.vertices_mm.row(mold.faces(f, k)).transpose();
      // At a corner the barycentric weights are exact: the corner's own UV (or the planar projection).
      const Eigen::Vector2d uv = mold_uv(mold, static_cast<int>(f), p, texture);
      mesh.vertices_mm.row(3 * i + k) = p.transpose();
      mesh.triangles(i, k) = static_cast<int>(3 * i + k);
      mesh.uv.row(3 * i + k) << uv.x(), 1.0 - uv.y();
    }
  }
  return mesh;
}

}  // namespace

RgbImage formed_appearance(const Pattern& pattern, int max_side_px)
{
  const int step =
      std::max(1, (std::max(pattern.width_px, pattern.height_px) + max_side_px - 1) / max_side_px);
  RgbImage image;
  image.width = std::max(1, (pattern.width_px + step - 1) / step);
  image.height = std::max(1, (pattern.height_px + step - 1) / step);
  image.rgb.assign(static_cast<std::size_t>(image.width) * image.height * 3, 255);
  for (int y = 0; y < image.height && y * step < pattern.height_px; ++y) {
    for (int x = 0; x < image.width && x * step < pattern.width_px; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * step) * pattern.width_px + x * step;
      if (pattern.covered[i] == 0) {
        continue;
      }
      const double ratio = std::max(static_cast<double>(pattern.area_ratio[i]), 1e-9);
      std::array<double, 4> shown{};
      for (std::size_t k = 0; k < 4; ++k) {
        shown[k] = pattern.cmyk[4 * i + k] / ratio;
      }
      const Eigen::Vector3d rgb = cmyk_to_rgb(shown);
      for (int k = 0; k < 3; ++k) {
        image.rgb[3 * (static_cast<std::size_t>(y) * image.width + x) + k] =
            static_cast<std::uint8_t>(std::lround(rgb[k] * 255.0));
      }
    }
  }
  return image;
}

PreviewViews render_preview(const FormedSheet& formed, const Pattern& pattern, const Mold& mold,
                            const PatternTexture& texture, const CollisionTarget& target, int panel_px)
{
  const auto start = std::chrono::steady_clock::now();
  PreviewViews out;
  out.views = standard_views();
  // About three texels per screen pixel across the sheet: sharp enough without mipmaps.
  const RgbImage appearance = formed_appearance(pattern, 3 * panel_px);
  RenderMesh sheet;
  sheet.vertices_mm = formed.positions_mm;
  sheet.triangles = formed.sheet.triangles;
  sheet.texture = &appearance;
  const Eigen::Vector2d rest_low(pattern.x_min_mm, pattern.y_max_mm - pattern.height_mm());
  const Eigen::Vector2d rest_high(pattern.x_min_mm + pattern.width_mm(), pattern.y_max_mm);
  sheet.uv.resize(formed.sheet.rest_mm.rows(), 2);
  for (Eigen::Index v = 0; v < formed.sheet.rest_mm.rows(); ++v) {
    sheet.uv.row(v) = rest_uv(formed.sheet.rest_mm.row(v).transpose(), rest_low, rest_high).transpose();
    const auto vi = static_cast<std::size_t>(v);
    if (formed.attached_step[vi] < 0) {
      sheet.vertex_rgb.push_back(kUnattachedTint);
    } else if (target.nearest(formed.positions_mm.row(v).transpose()).mold_face < 0) {
      sheet.vertex_rgb.push_back(kOnBedTint);
    } else {
      sheet.vertex_rgb.push_back(Eigen::Vector3f::Ones());
    }
  }
  const RgbImage model_image = texture_image(texture.texture, 3 * panel_px);
  RenderMesh model = target_mesh(mold, texture);
  model.texture = &model_image;

  // Frame the model and a margin of the sheet around it.
  Eigen::Vector3d low = mold.vertices_mm.colwise().minCoeff().transpose();
  Eigen::Vector3d high = mold.vertices_mm.colwise().maxCoeff().transpose();
  const double margin = 0.1 * (high - low).head<2>().maxCoeff();
  low.head<2>().array() -= margin;
  high.head<2>().array() += margin;
  low.z() = 0.0;
  const Eigen::Vector3d background(0.93, 0.95, 0.98);
  std::vector<std::vector<RgbImage>> rows =
      render_scenes({{sheet}, {model}}, out.views, low, high, panel_px, background, &out.px_per_mm);
  out.formed = std::move(rows[0]);
  out.target = std::move(rows[1]);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

void write_preview_png(const std::string& path, const PreviewViews& views, const std::string& title)
{
  std::vector<const RgbImage*> formed, target;
  std::vector<std::string> formed_captions, target_captions;
  for (std::size_t v = 0; v < views.views.size(); ++v) {
    formed.push_back(&views.formed[v]);
    target.push_back(&views.target[v]);
    formed_captions.push_back("formed sheet, " + views.views[v].name);
    target_captions.push_back("target (model's texture), " + views.views[v].name);
  }
  figure::PanelLayout layout;
  cairo_surface_t* surface =
      figure::panel_grid({formed, target}, {formed_captions, target_captions}, 0, 2, &layout);
  cairo_t* cr = cairo_create(surface);
  figure::draw_title(cr, title.empty() ? std::string("Preview of the formed result")
                                       : fmt::format("Preview of the formed result: {}", title));
  figure::draw_legend_row(cr, 10, layout.panels_bottom + figure::kFootBand - 12,
                          {{kUnattachedTint.cast<double>(), "sheet not attached (tint)", false, true},
                           {kOnBedTint.cast<double>(), "sheet on the bed (tint)", false, true}});
  figure::draw_scale_bar(cr, 10, layout.height - 12, views.px_per_mm);
  cairo_destroy(cr);
  figure::write_png(surface, path);
}

}  // namespace thermoform::sim
