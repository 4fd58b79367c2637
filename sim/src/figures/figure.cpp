#include "figures/figure.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "thermoform/sim/errors.hpp"

#include "output/output_file.hpp"

namespace thermoform::sim::figure {

void draw_title(cairo_t* cr, const std::string& text)
{
  cairo_save(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, 15);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_move_to(cr, 8, kTitleBand - 9);
  cairo_show_text(cr, text.c_str());
  cairo_restore(cr);
}

void draw_scale_bar(cairo_t* cr, double x, double y, double px_per_mm, double max_px)
{
  // The longest round length that fits: 1, 2 or 5 times a power of ten.
  double length_mm = 1.0;
  for (double decade = 1e-2; decade <= 1e4; decade *= 10) {
    for (double m : {1.0, 2.0, 5.0}) {
      if (m * decade * px_per_mm <= max_px) {
        length_mm = m * decade;
      }
    }
  }
  const double len = length_mm * px_per_mm;
  cairo_save(cr);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_rectangle(cr, x, y - 4, len, 4);
  cairo_fill(cr);
  cairo_set_line_width(cr, 1);
  for (double end : {x, x + len}) {
    cairo_move_to(cr, end + 0.5, y - 9);
    cairo_line_to(cr, end + 0.5, y);
  }
  cairo_stroke(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 12);
  cairo_move_to(cr, x + len + 6, y);
  cairo_show_text(cr, fmt::format("{:g} mm", length_mm).c_str());
  cairo_restore(cr);
}

double draw_legend_row(cairo_t* cr, double x, double y, const std::vector<LegendEntry>& entries)
{
  cairo_save(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 12);
  for (const LegendEntry& e : entries) {
    cairo_set_source_rgb(cr, e.rgb.x(), e.rgb.y(), e.rgb.z());
    if (e.dot) {
      cairo_new_sub_path(cr);
      cairo_arc(cr, x + 9, y - 4, 4, 0, 2 * M_PI);
      cairo_fill(cr);
    } else {
      const double dash[] = {4.0, 3.0};
      cairo_set_dash(cr, dash, e.dashed ? 2 : 0, 0);
      cairo_set_line_width(cr, 2.0);
      cairo_move_to(cr, x, y - 4);
      cairo_line_to(cr, x + 18, y - 4);
      cairo_stroke(cr);
      cairo_set_dash(cr, nullptr, 0, 0);
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, x + 23, y);
    cairo_show_text(cr, e.label.c_str());
    cairo_text_extents_t ext;
    cairo_text_extents(cr, e.label.c_str(), &ext);
    x += 23 + ext.x_advance + 16;
  }
  cairo_restore(cr);
  return x;
}

void draw_color_bar(cairo_t* cr, double x, double top, double height, Eigen::Vector3d (*colors)(double),
                    double lo, double hi, int ticks, const std::string& format, const std::string& caption)
{
  cairo_save(cr);
  for (int k = 0; k < static_cast<int>(height); ++k) {
    const Eigen::Vector3d c = colors(1.0 - k / height);
    cairo_set_source_rgb(cr, c.x(), c.y(), c.z());
    cairo_rectangle(cr, x, top + k, 20, 1);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, x, top, 20, height);
  cairo_stroke(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 12);
  for (int k = 0; k <= ticks; ++k) {
    const double y = top + height * (1.0 - static_cast<double>(k) / ticks);
    cairo_move_to(cr, x + 24, y + 4);
    cairo_show_text(cr, fmt::format(fmt::runtime(format), lo + (hi - lo) * k / ticks).c_str());
  }
  cairo_move_to(cr, x - 4, top - 6);
  cairo_show_text(cr, caption.c_str());
  cairo_restore(cr);
}

cairo_surface_t* panel_grid(const std::vector<std::vector<const RgbImage*>>& rows,
                            const std::vector<std::vector<std::string>>& captions, int right_px,
                            int foot_rows, PanelLayout* layout)
{
  constexpr int kGap = 8, kCaption = 18;
  PanelLayout l;
  std::size_t columns = 0;
  for (const auto& row : rows) {
    columns = std::max(columns, row.size());
    for (const RgbImage* image : row) {
      l.panel_px = std::max(l.panel_px, image->width);
    }
  }
  const int row_h = kCaption + l.panel_px + kGap;
  l.panels_top = kTitleBand;
  l.panels_right = kGap + static_cast<int>(columns) * (l.panel_px + kGap);
  l.panels_bottom = l.panels_top + static_cast<int>(rows.size()) * row_h;
  l.width = l.panels_right + right_px;
  l.height = l.panels_bottom + foot_rows * kFootBand;
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, l.width, l.height);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 12);
  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      const RgbImage& image = *rows[r][c];
      const int x0 = kGap + static_cast<int>(c) * (l.panel_px + kGap);
      const int y0 = l.panels_top + static_cast<int>(r) * row_h + kCaption;
      for (int y = 0; y < image.height; ++y) {
        auto* out =
            reinterpret_cast<std::uint32_t*>(data + static_cast<std::ptrdiff_t>(y0 + y) * stride) + x0;
        const std::uint8_t* in = image.rgb.data() + static_cast<std::size_t>(y) * image.width * 3;
        for (int x = 0; x < image.width; ++x) {
          out[x] = (static_cast<std::uint32_t>(in[3 * x]) << 16) |
                   (static_cast<std::uint32_t>(in[3 * x + 1]) << 8) | in[3 * x + 2];
        }
      }
    }
  }
  cairo_surface_mark_dirty(surface);
  cairo_set_source_rgb(cr, 0, 0, 0);
  for (std::size_t r = 0; r < rows.size() && r < captions.size(); ++r) {
    for (std::size_t c = 0; c < rows[r].size() && c < captions[r].size(); ++c) {
      cairo_move_to(cr, kGap + static_cast<double>(c) * (l.panel_px + kGap),
                    l.panels_top + static_cast<double>(r) * row_h + kCaption - 5);
      cairo_show_text(cr, captions[r][c].c_str());
    }
  }
  cairo_destroy(cr);
  if (layout != nullptr) {
    *layout = l;
  }
  return surface;
}

void write_png(cairo_surface_t* surface, const std::string& path)
{
  detail::PendingFile pending(path);
  const cairo_status_t status = cairo_surface_write_to_png(surface, pending.temp_path().c_str());
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    throw InputError(fmt::format("{}: cannot write ({})", path, cairo_status_to_string(status)));
  }
  pending.commit();
}

}  // namespace thermoform::sim::figure
