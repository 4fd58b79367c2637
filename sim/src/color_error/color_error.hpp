#pragma once
// The predicted colour error (docs/pattern.md, "Predicted colour error"): for every covered point of
// the model, the colour the formed sheet shows (the printed density diluted by the local stretch
// A'/A, after the pass clamp) against the texture's colour, as CIEDE2000 through Little CMS.

#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"

#include "forming/formed_sheet.hpp"
#include "pattern/pattern.hpp"

namespace thermoform::sim {

/// dE statistics over the covered model surface, weighted by formed area.
struct ColorErrorStats {
  double mean_de = 0.0;
  double p95_de = 0.0;
  double fraction_above = 0.0;  ///< area fraction with dE above ColorError::threshold_de
};

struct ColorError {
  double threshold_de = 5.0;
  ColorErrorStats compensated;    ///< density scaled by A'/A, then clamped to the passes
  ColorErrorStats uncompensated;  ///< the texture's density printed as is
  bool plan_compensates = true;   ///< which of the two the plan's pattern is
  double model_area_mm2 = 0.0;    ///< the model's surface above the bed (closing faces left out)
  double covered_area_mm2 = 0.0;  ///< formed area of the covered pattern pixels
  double unreached_area_mm2 = 0.0;
  double thin_sheet_mm = 0.0;  ///< sheets thinner than this are marked on the map
  /// Per sheet triangle, area-weighted mean dE of the plan's pattern; -1 where nothing is covered.
  std::vector<float> triangle_de;
  /// The map: the samples' grid over the pattern (every map_step-th pixel), row 0 at the top, covering
  /// the rest box [map_low_mm, map_high_mm]; per cell the plan's dE, -1 where not covered.
  int map_width = 0, map_height = 0, map_step = 1;
  Eigen::Vector2d map_low_mm = Eigen::Vector2d::Zero(), map_high_mm = Eigen::Vector2d::Zero();
  std::vector<float> map_de;
  /// Per map cell: it needs more passes than the clamp allows, or the sheet is thinner than
  /// thin_sheet_mm there.
  std::vector<char> map_flagged;

  [[nodiscard]] const ColorErrorStats& planned() const
  {
    return plan_compensates ? compensated : uncompensated;
  }
};

/// What the formed sheet shows where `target` (RGB in [0, 1]) was asked for, stretched by `area_ratio`
/// (A'/A), printed with or without compensation and clamped to `max_passes`: per CMYK channel,
/// density printed / A'/A. RGB in [0, 1].
[[nodiscard]] Eigen::Vector3d shown_rgb(const Eigen::Vector3d& target, double area_ratio, bool compensate,
                                        int max_passes);

/// CIEDE2000 between two sRGB colours (components in [0, 1]) through Little CMS (D50 Lab).
[[nodiscard]] double delta_e_2000(const Eigen::Vector3d& srgb_a, const Eigen::Vector3d& srgb_b);

/// The predicted error of `pattern` (computed from `formed` on `mold`); `plan_compensates` says which
/// mode the pattern was computed in, `thin_sheet_mm` which sheet thickness counts as too thin.
[[nodiscard]] ColorError predict_color_error(const Pattern& pattern, const FormedSheet& formed,
                                             const Mold& mold, bool plan_compensates, double thin_sheet_mm);

/// DIR/color_error.png: the formed sheet coloured by the plan's dE over the model (grey where the
/// sheet does not reach it), top view and two obliques, with a colour bar, a legend, the figures
/// and a scale in mm. Throws std::runtime_error naming `path` when it cannot be written.
void write_color_error_png(const std::string& path, const ColorError& error, const FormedSheet& formed,
                           const Mold& mold);

}  // namespace thermoform::sim
