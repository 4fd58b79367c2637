#include "pattern/previews.hpp"

#include <cairo.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "figures/figure.hpp"

namespace thermoform::sim {
namespace {

// Blue (no stretch) through cyan, green and yellow to red (the largest stretch).
Eigen::Vector3d heat_color(double t)
{
  static const Eigen::Vector3d stops[] = {
      {0.15, 0.25, 0.85}, {0.1, 0.8, 0.9}, {0.2, 0.8, 0.2}, {0.95, 0.9, 0.1}, {0.85, 0.1, 0.1}};
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(t));
  return (1 - (t - i)) * stops[i] + (t - i) * stops[i + 1];
}

}  // namespace

void write_stretch_map_png(const std::string& path, const Pattern& pattern)
{
  // At most ~900 px across: the map is for looking at, not for printing.
  const int step = std::max(1, (pattern.width_px + 899) / 900);
  const int w = (pattern.width_px + step - 1) / step;
  const int h = (pattern.height_px + step - 1) / step;
  constexpr int kBar = 120;
  const int top = figure::kTitleBand;
  const int canvas_h = top + std::max(h, 200) + figure::kFootBand;
  float lo = 1.0f, hi = 1.0f;
  for (std::size_t i = 0; i < pattern.triangle.size(); ++i) {
    if (pattern.triangle[i] >= 0) {
      lo = std::min(lo, pattern.area_ratio[i]);
      hi = std::max(hi, pattern.area_ratio[i]);
    }
  }
  hi = std::max(hi, lo + 0.5f);
  cairo_surface_t* surface =
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, std::max(w + kBar, 420), canvas_h);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  for (int y = 0; y < h; ++y) {
    auto* out = reinterpret_cast<std::uint32_t*>(data + static_cast<std::ptrdiff_t>(y + top) * stride);
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * step) * pattern.width_px + x * step;
      if (pattern.triangle[i] < 0) {
        continue;
      }
      const Eigen::Vector3d c = heat_color((pattern.area_ratio[i] - lo) / (hi - lo));
      out[x] = (static_cast<std::uint32_t>(c.x() * 255) << 16) |
               (static_cast<std::uint32_t>(c.y() * 255) << 8) | static_cast<std::uint32_t>(c.z() * 255);
    }
  }
  cairo_surface_mark_dirty(surface);
  figure::draw_title(cr, "Stretch A'/A over the flat sheet (formed area / printed area)");
  figure::draw_color_bar(cr, w + 20, top + 20, std::max(h, 200) - 40, heat_color, lo, hi, 4, "{:.2f}",
                         "A'/A");
  figure::draw_scale_bar(cr, 10, canvas_h - 12, (pattern.dpi / 25.4) / step);
  cairo_destroy(cr);
  figure::write_png(surface, path);
}

void write_vents_preview_png(const std::string& path, const Mold& mold, const SheetMesh& sheet,
                             const AirPocketForest& forest, const VentPlan& vents, double px_per_mm)
{
  const Eigen::Vector2d lo = sheet.rest_mm.colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = sheet.rest_mm.colwise().maxCoeff().transpose();
  const int w = static_cast<int>(std::ceil((hi.x() - lo.x()) * px_per_mm));
  const int h = static_cast<int>(std::ceil((hi.y() - lo.y()) * px_per_mm));
  const int top = figure::kTitleBand;
  // Three foot rows: the legend in two, then the scale bar.
  const int canvas_w = std::max(w, 480), canvas_h = top + h + 3 * figure::kFootBand;
  auto px = [&](double x, double y) {
    return Eigen::Vector2d((x - lo.x()) * px_per_mm, top + (hi.y() - y) * px_per_mm);
  };
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, canvas_w, canvas_h);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_set_source_rgb(cr, 0.97, 0.97, 0.95);
  cairo_rectangle(cr, 0, top, w, h);
  cairo_fill(cr);
  // The model from above, painter's order: lower faces first.
  std::vector<std::pair<double, Eigen::Index>> order;
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    const double z = (mold.vertices_mm(mold.faces(f, 0), 2) + mold.vertices_mm(mold.faces(f, 1), 2) +
                      mold.vertices_mm(mold.faces(f, 2), 2));
    order.emplace_back(z, f);
  }
  std::sort(order.begin(), order.end());
  const Eigen::Vector3d light = Eigen::Vector3d(-0.4, 0.4, 1.0).normalized();
  for (const auto& [z, f] : order) {
    const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(f, 0)).transpose();
    const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(f, 1)).transpose();
    const Eigen::Vector3d c = mold.vertices_mm.row(mold.faces(f, 2)).transpose();
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    if (!(n.z() > 0.0)) {
      continue;
    }
    const double shade = 0.35 + 0.6 * std::max(0.0, n.dot(light));
    cairo_set_source_rgb(cr, shade, shade, shade * 0.95);
    for (const Eigen::Vector3d& p : {a, b, c}) {
      const Eigen::Vector2d q = px(p.x(), p.y());
      cairo_line_to(cr, q.x(), q.y());
    }
    cairo_close_path(cr);
    cairo_fill_preserve(cr);
    cairo_set_line_width(cr, 0.3);
    cairo_stroke(cr);
  }
  // Outlines of the pockets at birth: region edges used by one region triangle only. Merged ones
  // (folded into their parent, no vent of their own) dashed and below the kept ones.
  const Eigen::Vector3d merged_rgb(0.55, 0.55, 0.55), plate_rgb(0.2, 0.5, 0.9), vented_rgb(0.95, 0.55, 0.1);
  const Eigen::Vector3d vent_rgb(0.85, 0.05, 0.05);
  std::vector<const AirPocket*> drawn;
  for (const AirPocket& pocket : forest.pockets) {
    if (!pocket.kept && !pocket.dropped) {
      drawn.push_back(&pocket);
    }
  }
  for (const AirPocket& pocket : forest.pockets) {
    if (pocket.kept) {
      drawn.push_back(&pocket);
    }
  }
  for (const AirPocket* kept_or_merged : drawn) {
    const AirPocket& pocket = *kept_or_merged;
    const double dash[] = {4.0, 3.0};
    cairo_set_dash(cr, dash, pocket.kept ? 0 : 2, 0);
    cairo_set_line_width(cr, pocket.kept ? 1.5 : 1.0);
    std::map<std::pair<int, int>, int> uses;
    for (int t : pocket.triangles) {
      for (int k = 0; k < 3; ++k) {
        ++uses[std::minmax(sheet.triangles(t, k), sheet.triangles(t, (k + 1) % 3))];
      }
    }
    std::map<int, Eigen::Index> row;
    for (std::size_t i = 0; i < pocket.region_vertices.size(); ++i) {
      row[pocket.region_vertices[i]] = static_cast<Eigen::Index>(i);
    }
    const Eigen::Vector3d& rgb = !pocket.kept ? merged_rgb : pocket.plate_vented ? plate_rgb : vented_rgb;
    cairo_set_source_rgb(cr, rgb.x(), rgb.y(), rgb.z());
    for (const auto& [edge, count] : uses) {
      if (count != 1) {
        continue;
      }
      const Eigen::Vector2d a = px(pocket.birth_positions_mm(row.at(edge.first), 0),
                                   pocket.birth_positions_mm(row.at(edge.first), 1));
      const Eigen::Vector2d b = px(pocket.birth_positions_mm(row.at(edge.second), 0),
                                   pocket.birth_positions_mm(row.at(edge.second), 1));
      cairo_move_to(cr, a.x(), a.y());
      cairo_line_to(cr, b.x(), b.y());
    }
    cairo_stroke(cr);
  }
  cairo_set_dash(cr, nullptr, 0, 0);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, 12);
  for (const Vent& vent : vents.vents) {
    const Eigen::Vector2d q = px(vent.position_mm.x(), vent.position_mm.y());
    cairo_set_source_rgb(cr, 0.85, 0.05, 0.05);
    cairo_new_sub_path(cr);
    cairo_arc(cr, q.x(), q.y(), std::max(3.0, 0.5 * px_per_mm), 0, 2 * M_PI);
    cairo_fill(cr);
    cairo_move_to(cr, q.x() + 6, q.y() - 6);
    cairo_show_text(cr, fmt::format("{}", vent.pocket_id).c_str());
  }
  figure::draw_title(cr, "Air pockets and vents, top view of the mold");
  figure::draw_legend_row(
      cr, 10, top + h + figure::kFootBand - 12,
      {{vented_rgb, "pocket, vented by a cut vent"}, {plate_rgb, "pocket, vented through the plate"}});
  figure::draw_legend_row(
      cr, 10, top + h + 2 * figure::kFootBand - 12,
      {{merged_rgb, "merged into its parent", true}, {vent_rgb, "vent (number: its pocket)", false, true}});
  figure::draw_scale_bar(cr, 10, canvas_h - 12, px_per_mm);
  cairo_destroy(cr);
  figure::write_png(surface, path);
}

}  // namespace thermoform::sim
