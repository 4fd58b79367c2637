#include "pattern/previews.hpp"

#include <cairo.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "output/output_file.hpp"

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

void finish_png(cairo_surface_t* surface, const std::string& path)
{
  detail::PendingFile pending(path);
  const cairo_status_t status = cairo_surface_write_to_png(surface, pending.temp_path().c_str());
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error(fmt::format("{}: cannot write ({})", path, cairo_status_to_string(status)));
  }
  pending.commit();
}

}  // namespace

void write_stretch_map_png(const std::string& path, const Pattern& pattern)
{
  // At most ~900 px across: the map is for looking at, not for printing.
  const int step = std::max(1, (pattern.width_px + 899) / 900);
  const int w = (pattern.width_px + step - 1) / step;
  const int h = (pattern.height_px + step - 1) / step;
  constexpr int kBar = 120;
  float lo = 1.0f, hi = 1.0f;
  for (std::size_t i = 0; i < pattern.triangle.size(); ++i) {
    if (pattern.triangle[i] >= 0) {
      lo = std::min(lo, pattern.area_ratio[i]);
      hi = std::max(hi, pattern.area_ratio[i]);
    }
  }
  hi = std::max(hi, lo + 0.5f);
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w + kBar, std::max(h, 200));
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  for (int y = 0; y < h; ++y) {
    auto* out = reinterpret_cast<std::uint32_t*>(data + static_cast<std::ptrdiff_t>(y) * stride);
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
  // The color bar with five labelled ticks.
  const double bar_x = w + 20, bar_top = 20, bar_h = std::max(h, 200) - 40;
  for (int k = 0; k < static_cast<int>(bar_h); ++k) {
    const Eigen::Vector3d c = heat_color(1.0 - k / bar_h);
    cairo_set_source_rgb(cr, c.x(), c.y(), c.z());
    cairo_rectangle(cr, bar_x, bar_top + k, 20, 1);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, bar_x, bar_top, 20, bar_h);
  cairo_stroke(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 12);
  for (int k = 0; k <= 4; ++k) {
    const double y = bar_top + bar_h * (1.0 - k / 4.0);
    cairo_move_to(cr, bar_x + 24, y + 4);
    cairo_show_text(cr, fmt::format("{:.2f}", lo + (hi - lo) * k / 4.0).c_str());
  }
  cairo_move_to(cr, bar_x - 4, bar_top - 6);
  cairo_show_text(cr, "A'/A");
  cairo_destroy(cr);
  finish_png(surface, path);
}

void write_vents_preview_png(const std::string& path, const Mold& mold, const SheetMesh& sheet,
                             const AirPocketForest& forest, const VentPlan& vents, double px_per_mm)
{
  const Eigen::Vector2d lo = sheet.rest_mm.colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = sheet.rest_mm.colwise().maxCoeff().transpose();
  const int w = static_cast<int>(std::ceil((hi.x() - lo.x()) * px_per_mm));
  const int h = static_cast<int>(std::ceil((hi.y() - lo.y()) * px_per_mm));
  auto px = [&](double x, double y) {
    return Eigen::Vector2d((x - lo.x()) * px_per_mm, (hi.y() - y) * px_per_mm);
  };
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 0.97, 0.97, 0.95);
  cairo_paint(cr);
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
  // Outlines of the kept pockets at birth: region edges used by one region triangle only.
  cairo_set_line_width(cr, 1.5);
  for (const AirPocket& pocket : forest.pockets) {
    if (!pocket.kept) {
      continue;
    }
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
    pocket.plate_vented ? cairo_set_source_rgb(cr, 0.2, 0.5, 0.9) : cairo_set_source_rgb(cr, 0.95, 0.55, 0.1);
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
  cairo_destroy(cr);
  finish_png(surface, path);
}

}  // namespace thermoform::sim
