#pragma once
// DIR/preview.png: the formed sheet with its pattern, as it will look (the printed density diluted by
// the stretch), beside the target (the model with its own texture), from the same three views.

#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"

#include "distance/collision_target.hpp"
#include "forming/formed_sheet.hpp"
#include "pattern/pattern.hpp"
#include "render/offscreen_renderer.hpp"

namespace thermoform::sim {

/// The pattern as the formed sheet shows it: each pixel's printed CMYK density divided by its A'/A
/// (Sec. 5, Fig. 6), as RGB; white where nothing is printed. At most `max_side_px` on its longer side
/// (every n-th pixel), row 0 at the top as the pattern.
[[nodiscard]] RgbImage formed_appearance(const Pattern& pattern, int max_side_px = 2048);

/// The rendered views of the preview.
struct PreviewViews {
  std::vector<View> views;
  std::vector<RgbImage> formed;  ///< the formed sheet, textured with formed_appearance()
  std::vector<RgbImage> target;  ///< the model with its texture
  double px_per_mm = 1.0;
  double seconds = 0.0;  ///< rendering time
};

/// Renders both rows at `panel_px` square. Unattached sheet is tinted magenta, sheet on the bed grey
/// (`target` decides which attached vertices lie on the bed).
[[nodiscard]] PreviewViews render_preview(const FormedSheet& formed, const Pattern& pattern, const Mold& mold,
                                          const PatternTexture& texture, const CollisionTarget& target,
                                          int panel_px = 360);

/// Composes `views` into `path` with title, legend and scale bar. Throws std::runtime_error naming
/// `path` when it cannot be written.
void write_preview_png(const std::string& path, const PreviewViews& views, const std::string& title);

}  // namespace thermoform::sim
