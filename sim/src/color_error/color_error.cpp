#include "color_error/color_error.hpp"

#include <fmt/format.h>
#include <lcms2.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "figures/figure.hpp"
#include "gltf/formed_gltf.hpp"
#include "render/offscreen_renderer.hpp"

namespace thermoform::sim {
namespace {

/// sRGB (8 bit) -> CIE Lab (D50), one transform for a whole batch.
class SrgbToLab {
 public:
  SrgbToLab()
  {
    cmsHPROFILE srgb = cmsCreate_sRGBProfile();
    cmsHPROFILE lab = cmsCreateLab4Profile(nullptr);
    transform_ = cmsCreateTransform(srgb, TYPE_RGB_8, lab, TYPE_Lab_DBL, INTENT_RELATIVE_COLORIMETRIC, 0);
    cmsCloseProfile(srgb);
    cmsCloseProfile(lab);
    if (transform_ == nullptr) {
      throw std::runtime_error("color error: Little CMS cannot make the sRGB -> Lab transform");
    }
  }
  SrgbToLab(const SrgbToLab&) = delete;
  SrgbToLab& operator=(const SrgbToLab&) = delete;
  ~SrgbToLab() { cmsDeleteTransform(transform_); }

  [[nodiscard]] std::vector<cmsCIELab> operator()(const std::vector<std::uint8_t>& rgb) const
  {
    std::vector<cmsCIELab> lab(rgb.size() / 3);
    cmsDoTransform(transform_, rgb.data(), lab.data(), static_cast<cmsUInt32Number>(lab.size()));
    return lab;
  }

 private:
  cmsHTRANSFORM transform_ = nullptr;
};

std::uint8_t to_byte(double v)
{
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
}

ColorErrorStats weighted_stats(const std::vector<float>& de, const std::vector<float>& weight,
                               double threshold)
{
  ColorErrorStats s;
  double total = 0.0, sum = 0.0, above = 0.0;
  std::vector<std::size_t> order(de.size());
  for (std::size_t i = 0; i < de.size(); ++i) {
    order[i] = i;
    total += weight[i];
    sum += static_cast<double>(de[i]) * weight[i];
    above += de[i] > threshold ? weight[i] : 0.0;
  }
  if (total <= 0.0) {
    return s;
  }
  s.mean_de = sum / total;
  s.fraction_above = above / total;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return de[a] < de[b]; });
  double run = 0.0;
  for (std::size_t i : order) {
    run += weight[i];
    s.p95_de = de[i];
    if (run >= 0.95 * total) {
      break;
    }
  }
  return s;
}

// Green (no error) through yellow (dE 5) to red (dE 10 and more).
Eigen::Vector3d error_color(double t)
{
  static const Eigen::Vector3d stops[] = {{0.1, 0.6, 0.2}, {0.95, 0.85, 0.1}, {0.8, 0.05, 0.05}};
  t = std::clamp(t, 0.0, 1.0) * 2.0;
  const int i = std::min(1, static_cast<int>(t));
  return (1 - (t - i)) * stops[i] + (t - i) * stops[i + 1];
}

constexpr double kMapMaxDe = 10.0;

}  // namespace

Eigen::Vector3d shown_rgb(const Eigen::Vector3d& target, double area_ratio, bool compensate, int max_passes)
{
  const std::array<double, 4> wanted = rgb_to_cmyk(target);
  const double ratio = std::max(area_ratio, 1e-9);
  std::array<double, 4> shown{};
  for (std::size_t k = 0; k < 4; ++k) {
    const double printed =
        compensate ? std::min(wanted[k] * ratio, static_cast<double>(max_passes)) : wanted[k];
    shown[k] = printed / ratio;  // the ink spreads over the stretched area (Sec. 5, Fig. 6)
  }
  return cmyk_to_rgb(shown);
}

double delta_e_2000(const Eigen::Vector3d& srgb_a, const Eigen::Vector3d& srgb_b)
{
  const SrgbToLab to_lab;
  const std::vector<cmsCIELab> lab = to_lab({to_byte(srgb_a.x()), to_byte(srgb_a.y()), to_byte(srgb_a.z()),
                                             to_byte(srgb_b.x()), to_byte(srgb_b.y()), to_byte(srgb_b.z())});
  return cmsCIE2000DeltaE(&lab[0], &lab[1], 1.0, 1.0, 1.0);
}

ColorError predict_color_error(const Pattern& pattern, const FormedSheet& formed, const Mold& mold,
                               bool plan_compensates, double thin_sheet_mm)
{
  ColorError e;
  e.plan_compensates = plan_compensates;
  e.thin_sheet_mm = thin_sheet_mm;
  const auto n_tris = static_cast<std::size_t>(formed.sheet.triangles.rows());
  e.triangle_de.assign(n_tris, -1.0f);
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    if (mold.closing_faces_begin >= 0 && f >= mold.closing_faces_begin) {
      continue;
    }
    const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(f, 0)).transpose();
    const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(f, 1)).transpose();
    const Eigen::Vector3d c = mold.vertices_mm.row(mold.faces(f, 2)).transpose();
    if (std::max({a.z(), b.z(), c.z()}) >= 1e-6) {
      e.model_area_mm2 += 0.5 * (b - a).cross(c - a).norm();
    }
  }
  // At most about a quarter million samples (the statistics do not change beyond): every step-th pixel
  // in both directions, each standing for step^2 pixels.
  const std::size_t n = pattern.covered.size();
  const int step = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n) / 2.5e5))));
  const double sample_mm2 = pattern.pixel_mm() * pattern.pixel_mm() * step * step;
  e.map_step = step;
  e.map_width = (pattern.width_px + step - 1) / step;
  e.map_height = (pattern.height_px + step - 1) / step;
  e.map_low_mm =
      Eigen::Vector2d(pattern.x_min_mm, pattern.y_max_mm - e.map_height * step * pattern.pixel_mm());
  e.map_high_mm =
      Eigen::Vector2d(pattern.x_min_mm + e.map_width * step * pattern.pixel_mm(), pattern.y_max_mm);
  e.map_de.assign(static_cast<std::size_t>(e.map_width) * e.map_height, -1.0f);
  e.map_flagged.assign(e.map_de.size(), 0);
  std::vector<std::uint8_t> target, with, without;
  std::vector<float> weight;
  std::vector<int> triangle;
  std::vector<std::size_t> cell;
  const bool has_thickness = formed.thickness_mm.size() == static_cast<Eigen::Index>(n_tris);
  for (int y = 0; y < pattern.height_px; y += step) {
    for (int x = 0; x < pattern.width_px; x += step) {
      const std::size_t i = static_cast<std::size_t>(y) * pattern.width_px + x;
      if (pattern.covered[i] == 0) {
        continue;
      }
      const double ratio = pattern.area_ratio[i];
      const Eigen::Vector3d t(pattern.target_rgb[3 * i] / 255.0, pattern.target_rgb[3 * i + 1] / 255.0,
                              pattern.target_rgb[3 * i + 2] / 255.0);
      const Eigen::Vector3d a = shown_rgb(t, ratio, true, pattern.max_passes);
      const Eigen::Vector3d b = shown_rgb(t, ratio, false, pattern.max_passes);
      for (int k = 0; k < 3; ++k) {
        target.push_back(pattern.target_rgb[3 * i + k]);
        with.push_back(to_byte(a[k]));
        without.push_back(to_byte(b[k]));
      }
      weight.push_back(static_cast<float>(sample_mm2 * ratio));
      triangle.push_back(pattern.triangle[i]);
      cell.push_back(static_cast<std::size_t>(y / step) * e.map_width + x / step);
      const std::array<double, 4> cmyk = rgb_to_cmyk(t);
      const bool clamped =
          plan_compensates && *std::max_element(cmyk.begin(), cmyk.end()) * ratio > pattern.max_passes;
      const bool thin = has_thickness &&
                        formed.thickness_mm[static_cast<Eigen::Index>(pattern.triangle[i])] < thin_sheet_mm;
      e.map_flagged[cell.back()] = clamped || thin ? 1 : 0;
    }
  }
  const SrgbToLab to_lab;
  const std::vector<cmsCIELab> lab_target = to_lab(target), lab_with = to_lab(with),
                               lab_without = to_lab(without);
  std::vector<float> de_with(lab_target.size()), de_without(lab_target.size());
  std::vector<double> tri_sum(n_tris, 0.0), tri_weight(n_tris, 0.0);
  for (std::size_t s = 0; s < lab_target.size(); ++s) {
    de_with[s] = static_cast<float>(cmsCIE2000DeltaE(&lab_target[s], &lab_with[s], 1.0, 1.0, 1.0));
    de_without[s] = static_cast<float>(cmsCIE2000DeltaE(&lab_target[s], &lab_without[s], 1.0, 1.0, 1.0));
    const auto t = static_cast<std::size_t>(triangle[s]);
    const float planned = plan_compensates ? de_with[s] : de_without[s];
    e.map_de[cell[s]] = planned;
    tri_sum[t] += static_cast<double>(planned) * weight[s];
    tri_weight[t] += weight[s];
    e.covered_area_mm2 += weight[s];
  }
  for (std::size_t t = 0; t < n_tris; ++t) {
    if (tri_weight[t] > 0.0) {
      e.triangle_de[t] = static_cast<float>(tri_sum[t] / tri_weight[t]);
    }
  }
  e.compensated = weighted_stats(de_with, weight, e.threshold_de);
  e.uncompensated = weighted_stats(de_without, weight, e.threshold_de);
  e.unreached_area_mm2 = std::max(0.0, e.model_area_mm2 - e.covered_area_mm2);
  return e;
}

void write_color_error_png(const std::string& path, const ColorError& error, const FormedSheet& formed,
                           const Mold& mold)
{
  const Eigen::Vector3d flag_rgb(0.75, 0.2, 0.85), unreached_rgb(0.6, 0.6, 0.6);
  // The model in grey underneath: where the coloured sheet does not cover it, the sheet misses it.
  RenderMesh model;
  model.vertices_mm = mold.vertices_mm;
  model.triangles =
      mold.closing_faces_begin >= 0 ? Triangles(mold.faces.topRows(mold.closing_faces_begin)) : mold.faces;
  model.vertex_rgb.assign(static_cast<std::size_t>(model.vertices_mm.rows()), unreached_rgb.cast<float>());
  // The sheet triangles that touch the model, textured with the map (white where a cell is not on it).
  RgbImage map;
  map.width = error.map_width;
  map.height = error.map_height;
  map.rgb.assign(static_cast<std::size_t>(map.width) * map.height * 3, 255);
  for (std::size_t c = 0; c < error.map_de.size(); ++c) {
    if (error.map_de[c] < 0.0f) {
      continue;
    }
    const Eigen::Vector3d rgb =
        error.map_flagged[c] != 0 ? flag_rgb : error_color(error.map_de[c] / kMapMaxDe);
    for (int k = 0; k < 3; ++k) {
      map.rgb[3 * c + static_cast<std::size_t>(k)] = to_byte(rgb[k]);
    }
  }
  RenderMesh sheet;
  sheet.vertices_mm = formed.positions_mm;
  sheet.texture = &map;
  sheet.uv.resize(formed.sheet.rest_mm.rows(), 2);
  for (Eigen::Index v = 0; v < formed.sheet.rest_mm.rows(); ++v) {
    sheet.uv.row(v) =
        rest_uv(formed.sheet.rest_mm.row(v).transpose(), error.map_low_mm, error.map_high_mm).transpose();
  }
  std::vector<Eigen::Index> shown;
  for (std::size_t t = 0; t < error.triangle_de.size(); ++t) {
    if (error.triangle_de[t] >= 0.0f) {
      shown.push_back(static_cast<Eigen::Index>(t));
    }
  }
  sheet.triangles.resize(static_cast<Eigen::Index>(shown.size()), 3);
  for (std::size_t i = 0; i < shown.size(); ++i) {
    sheet.triangles.row(static_cast<Eigen::Index>(i)) = formed.sheet.triangles.row(shown[i]);
  }
  const Eigen::Vector3d low = mold.vertices_mm.colwise().minCoeff().transpose();
  const Eigen::Vector3d high = mold.vertices_mm.colwise().maxCoeff().transpose();
  const std::vector<View> views = standard_views();
  double px_per_mm = 1.0;
  const std::vector<RgbImage> images =
      render_scenes({{model, sheet}}, views, low, high, 360, Eigen::Vector3d(1, 1, 1), &px_per_mm).front();
  std::vector<const RgbImage*> row;
  std::vector<std::string> captions;
  for (std::size_t v = 0; v < views.size(); ++v) {
    row.push_back(&images[v]);
    captions.push_back(views[v].name);
  }
  figure::PanelLayout layout;
  cairo_surface_t* surface = figure::panel_grid({row}, {captions}, 110, 3, &layout);
  cairo_t* cr = cairo_create(surface);
  figure::draw_title(cr, fmt::format("Predicted colour error, CIEDE2000 ({} colour compensation)",
                                     error.plan_compensates ? "with" : "without"));
  figure::draw_color_bar(cr, layout.panels_right + 20, layout.panels_top + 40, layout.panel_px - 40,
                         error_color, 0.0, kMapMaxDe, 4, "{:.1f}", "dE2000");
  const ColorErrorStats& s = error.planned();
  const double unreached =
      error.model_area_mm2 > 0 ? 100.0 * error.unreached_area_mm2 / error.model_area_mm2 : 0.0;
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 12);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_move_to(cr, 10, layout.panels_bottom + figure::kFootBand - 12);
  cairo_show_text(cr,
                  fmt::format("mean dE {:.2f}, p95 {:.2f}, {:.1f} % of the covered area above dE {:g} "
                              "(without compensation: mean {:.2f}, p95 {:.2f}); the sheet misses {:.1f} % "
                              "of the model",
                              s.mean_de, s.p95_de, 100.0 * s.fraction_above, error.threshold_de,
                              error.uncompensated.mean_de, error.uncompensated.p95_de, unreached)
                      .c_str());
  figure::draw_legend_row(
      cr, 10, layout.panels_bottom + 2 * figure::kFootBand - 12,
      {{unreached_rgb, "model the sheet does not reach", false, true},
       {flag_rgb,
        fmt::format("needs more passes than allowed, or sheet under {:.2f} mm", error.thin_sheet_mm), false,
        true}});
  figure::draw_scale_bar(cr, 10, layout.height - 12, px_per_mm);
  cairo_destroy(cr);
  figure::write_png(surface, path);
}

}  // namespace thermoform::sim
