// The calibration's error heat map, drawn with cairo.
#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include "thermoform/sim/calibration.hpp"
#include "thermoform/sim/errors.hpp"

#include "figures/figure.hpp"

namespace thermoform::sim {
namespace {

// A perceptually ordered dark-blue -> yellow ramp (samples of viridis).
std::array<double, 3> ramp(double t)
{
  static constexpr std::array<std::array<double, 3>, 6> stops = {{{0.267, 0.005, 0.329},
                                                                  {0.254, 0.265, 0.530},
                                                                  {0.164, 0.471, 0.558},
                                                                  {0.135, 0.659, 0.518},
                                                                  {0.478, 0.821, 0.318},
                                                                  {0.993, 0.906, 0.144}}};
  t = std::clamp(t, 0.0, 1.0) * (stops.size() - 1);
  const auto k = std::min<std::size_t>(static_cast<std::size_t>(t), stops.size() - 2);
  const double f = t - static_cast<double>(k);
  std::array<double, 3> c{};
  for (std::size_t d = 0; d < 3; ++d) {
    c[d] = stops[k][d] * (1 - f) + stops[k + 1][d] * f;
  }
  return c;
}

void text_centered(cairo_t* cr, double x, double y, const std::string& s)
{
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_move_to(cr, x - e.width / 2 - e.x_bearing, y);
  cairo_show_text(cr, s.c_str());
}

}  // namespace

void write_error_map_png(const CalibrationResult& result, const std::filesystem::path& file)
{
  const std::vector<double> s_values = result.grid.sigma0.values();
  const std::vector<double> k_values = result.grid.hardening.values();
  const int ns = static_cast<int>(s_values.size());
  const int nk = static_cast<int>(k_values.size());

  double lo = std::numeric_limits<double>::infinity();
  double hi = 0.0;
  for (const CalibrationRun& r : result.runs) {
    if (r.round == 0 && r.ok) {
      lo = std::min(lo, r.rms_mm);
      hi = std::max(hi, r.rms_mm);
    }
  }
  if (!std::isfinite(lo)) {
    lo = 0.0;
    hi = 1.0;
  }
  // Errors span decades near the minimum: a log scale keeps the valley visible.
  const double log_lo = std::log(std::max(lo, 1e-6));
  const double log_hi = std::max(std::log(std::max(hi, 1e-6)), log_lo + 1e-9);

  const int cell_px = std::max(24, 480 / std::max(ns, nk));
  constexpr int left = 90;
  constexpr int bottom = 70;
  constexpr int top = 40;
  constexpr int bar_w = 110;
  const int plot_w = ns * cell_px;
  const int plot_h = nk * cell_px;
  const int width = left + plot_w + bar_w;
  const int height = top + plot_h + bottom;

  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);

  for (const CalibrationRun& r : result.runs) {
    if (r.round != 0 || r.i >= ns || r.j >= nk) {
      continue;
    }
    const double x = left + r.i * cell_px;
    const double y = top + (nk - 1 - r.j) * cell_px;  // K grows upwards
    if (r.ok) {
      const auto c = ramp((std::log(std::max(r.rms_mm, 1e-6)) - log_lo) / (log_hi - log_lo));
      cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    } else {
      cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);  // failed run
    }
    cairo_rectangle(cr, x, y, cell_px, cell_px);
    cairo_fill(cr);
  }

  if (result.best && result.best->round == 0) {
    const double cx = left + (result.best->i + 0.5) * cell_px;
    const double cy = top + (nk - 1 - result.best->j + 0.5) * cell_px;
    cairo_set_source_rgb(cr, 1, 0.1, 0.1);
    cairo_set_line_width(cr, 2.5);
    cairo_arc(cr, cx, cy, cell_px * 0.38, 0, 2 * M_PI);
    cairo_stroke(cr);
  }

  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, left, top, plot_w, plot_h);
  cairo_stroke(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 11);
  const int s_step = std::max(1, ns / 5);
  for (int i = 0; i < ns; i += s_step) {
    text_centered(cr, left + (i + 0.5) * cell_px, top + plot_h + 16, fmt::format("{:.0f}", s_values[i]));
  }
  const int k_step = std::max(1, nk / 5);
  for (int j = 0; j < nk; j += k_step) {
    const std::string label = fmt::format("{:.0f}", k_values[j]);
    cairo_text_extents_t e;
    cairo_text_extents(cr, label.c_str(), &e);
    cairo_move_to(cr, left - 6 - e.width, top + (nk - 1 - j + 0.5) * cell_px + e.height / 2);
    cairo_show_text(cr, label.c_str());
  }
  cairo_set_font_size(cr, 13);
  text_centered(cr, left + plot_w / 2.0, top + plot_h + 40, "initial yield stress sigma0 [Pa]");
  cairo_save(cr);
  cairo_text_extents_t ylabel;
  cairo_text_extents(cr, "hardening coefficient K [Pa]", &ylabel);
  cairo_move_to(cr, 22, top + plot_h / 2.0 + ylabel.width / 2);
  cairo_rotate(cr, -M_PI / 2);
  cairo_show_text(cr, "hardening coefficient K [Pa]");
  cairo_restore(cr);
  text_centered(cr, left + plot_w / 2.0, 24, "RMS position error of the measured points");

  // Color bar with its end values.
  const double bx = left + plot_w + 20;
  for (int y = 0; y < plot_h; ++y) {
    const auto c = ramp(1.0 - static_cast<double>(y) / std::max(1, plot_h - 1));
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_rectangle(cr, bx, top + y, 18, 1);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_font_size(cr, 11);
  cairo_move_to(cr, bx + 22, top + 10);
  cairo_show_text(cr, fmt::format("{:.3g} mm", hi).c_str());
  cairo_move_to(cr, bx + 22, top + plot_h);
  cairo_show_text(cr, fmt::format("{:.3g} mm", lo).c_str());
  cairo_move_to(cr, bx + 22, top + plot_h / 2.0);
  cairo_show_text(cr, "(log)");

  cairo_destroy(cr);
  figure::write_png(surface, file.string());
}

}  // namespace thermoform::sim
