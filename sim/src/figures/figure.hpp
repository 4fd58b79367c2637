#pragma once
// What every picture a person looks at carries besides its content: a title, a scale bar in mm, a
// legend and a colour bar. Drawn with cairo into a context the picture owns; the PNG is written
// atomically through output/.

#include <cairo.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "render/offscreen_renderer.hpp"

namespace thermoform::sim::figure {

/// Height in px of the band write_title() fills at the top of a picture.
inline constexpr int kTitleBand = 28;
/// Height in px of the band a scale bar (and a one-line legend) needs at the bottom.
inline constexpr int kFootBand = 34;

/// `text` in bold at the top left, inside the kTitleBand band.
void draw_title(cairo_t* cr, const std::string& text);

/// A black scale bar with its length in mm, its left end at (`x`, `y`) px: the longest of 1, 2, 5 x 10^k mm
/// that fits in `max_px` at `px_per_mm`.
void draw_scale_bar(cairo_t* cr, double x, double y, double px_per_mm, double max_px = 160.0);

struct LegendEntry {
  Eigen::Vector3d rgb;
  std::string label;
  bool dashed = false;  ///< a dashed line sample instead of a solid one
  bool dot = false;     ///< a filled dot instead of a line
};

/// Legend entries in one row from (`x`, `y`) px (baseline of the text); returns the x after the last.
double draw_legend_row(cairo_t* cr, double x, double y, const std::vector<LegendEntry>& entries);

/// A vertical colour bar of `colors` (0 at the bottom, 1 at the top) at (`x`, `top`), `height` px tall,
/// with `ticks` + 1 labels from `lo` to `hi` (printed with `format`, e.g. "{:.1f}") and `caption` above it.
void draw_color_bar(cairo_t* cr, double x, double top, double height, Eigen::Vector3d (*colors)(double),
                    double lo, double hi, int ticks, const std::string& format, const std::string& caption);

/// Where panel_grid() put things, in px.
struct PanelLayout {
  int panel_px = 0;
  int width = 0, height = 0;
  int panels_right = 0;   ///< x right of the last column (a colour bar goes here)
  int panels_bottom = 0;  ///< y below the last row (the foot rows start here)
  int panels_top = 0;
};

/// A white picture holding `rows` of equally sized square images side by side, each with its caption
/// from `captions` (same shape) above it, a title band on top, `right_px` free on the right and
/// `foot_rows` x kFootBand free below. The caller draws the rest and writes it with write_png().
[[nodiscard]] cairo_surface_t* panel_grid(const std::vector<std::vector<const RgbImage*>>& rows,
                                          const std::vector<std::vector<std::string>>& captions, int right_px,
                                          int foot_rows, PanelLayout* layout);

/// Writes `surface` to `path` as PNG through a temporary file and destroys it. Throws
/// InputError (an unwritable output is the user's to fix) naming `path` when cairo cannot write it.
void write_png(cairo_surface_t* surface, const std::string& path);

}  // namespace thermoform::sim::figure
