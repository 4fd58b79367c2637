#pragma once
// What every picture the plan writes shares: the PNG written atomically, and the furniture a reader needs
// (a title, a scale bar in mm, legend entries).

#include <cairo.h>

#include <Eigen/Core>
#include <filesystem>
#include <string>

namespace thermoform::sim::detail {

/// Writes `surface` as PNG to `path` through a temporary file, then destroys the surface. Throws
/// InputError naming the path when it cannot be written.
void write_png(cairo_surface_t* surface, const std::filesystem::path& path);

/// A bold title with its baseline at (x, y).
void draw_title(cairo_t* cr, double x, double y, const std::string& title);

/// A scale bar starting at (x, y): a round length (1, 2, 5 x 10^k mm) up to a quarter of `extent_mm`,
/// drawn `px_per_mm` long per mm, labelled in mm.
void draw_scale_bar(cairo_t* cr, double x, double y, double px_per_mm, double extent_mm);

/// A legend entry at (x, y): a filled swatch of `rgb` and its label.
void draw_legend_entry(cairo_t* cr, double x, double y, const Eigen::Vector3d& rgb, const std::string& label);

}  // namespace thermoform::sim::detail
