#include "output/picture.hpp"

#include <fmt/format.h>

#include <cmath>

#include "thermoform/sim/errors.hpp"

#include "output/output_file.hpp"

namespace thermoform::sim::detail {

void write_png(cairo_surface_t* surface, const std::filesystem::path& path)
{
  PendingFile pending(path);
  const cairo_status_t status = cairo_surface_write_to_png(surface, pending.temp_path().c_str());
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    throw InputError(fmt::format("{}: cannot write ({})", path.string(), cairo_status_to_string(status)));
  }
  pending.commit();
}

void draw_title(cairo_t* cr, double x, double y, const std::string& title)
{
  cairo_save(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, 15);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_move_to(cr, x, y);
  cairo_show_text(cr, title.c_str());
  cairo_restore(cr);
}

void draw_scale_bar(cairo_t* cr, double x, double y, double px_per_mm, double extent_mm)
{
  const double target = std::max(extent_mm / 4.0, 1e-3);
  const double decade = std::pow(10.0, std::floor(std::log10(target)));
  double length_mm = decade;
  for (const double step : {2.0, 5.0, 10.0}) {
    if (step * decade <= target) {
      length_mm = step * decade;
    }
  }
  cairo_save(cr);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_set_line_width(cr, 3.0);
  cairo_move_to(cr, x, y);
  cairo_line_to(cr, x + length_mm * px_per_mm, y);
  cairo_stroke(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 11);
  cairo_move_to(cr, x + length_mm * px_per_mm + 6, y + 4);
  cairo_show_text(cr, fmt::format("{:g} mm", length_mm).c_str());
  cairo_restore(cr);
}

void draw_legend_entry(cairo_t* cr, double x, double y, const Eigen::Vector3d& rgb, const std::string& label)
{
  cairo_save(cr);
  cairo_set_source_rgb(cr, rgb.x(), rgb.y(), rgb.z());
  cairo_rectangle(cr, x, y - 10, 12, 12);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 11);
  cairo_move_to(cr, x + 18, y);
  cairo_show_text(cr, label.c_str());
  cairo_restore(cr);
}

}  // namespace thermoform::sim::detail
