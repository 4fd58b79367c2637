#pragma once
// The print pattern (Sec. 4.3): for every pixel of the flat sheet, the color
// of the model surface it ends up on, in CMYK pigment density, compensated
// for the stretch of its triangle.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"

#include "distance/collision_target.hpp"
#include "forming/formed_sheet.hpp"
#include "pattern/texture.hpp"

namespace thermoform::sim {

/// What the user asked to color the model with; the first that applies wins:
/// grid, texture_path, color, the model's own texture, default_color.
struct TextureRequest {
  bool grid = false;                     ///< --grid-texture
  std::string texture_path;              ///< --texture (overrides the model's material)
  std::optional<Eigen::Vector3d> color;  ///< --color, RGB in [0, 1]
  Eigen::Vector3d default_color = Eigen::Vector3d(0.75, 0.75, 0.75);
};

/// The texture the pattern samples and how UVs are found.
struct PatternTexture {
  Texture texture;
  bool planar_uv = false;  ///< UV = top-view projection of the mold's footprint square
  Eigen::Vector2d planar_origin_mm = Eigen::Vector2d::Zero();  ///< machine x-y of UV (0, 0)
  double planar_side_mm = 1.0;                                 ///< footprint square side (UV 1)
  std::vector<std::string> notes;                              ///< fallbacks taken, for the plan's warnings
};

/// Resolves `request` against `mold`. A grid on a model without UVs uses the
/// planar projection (stated in notes). An image texture on a model without
/// UVs is an InputError naming the model; so are missing or broken textures.
[[nodiscard]] PatternTexture choose_pattern_texture(const Mold& mold, const TextureRequest& request);

struct PatternOptions {
  double dpi = 300.0;
  bool compensate = true;  ///< scale density by A'/A (--no-color-compensation turns it off)
  /// Formed points farther from the mold stay blank. Attached vertices rest h0/2 = 0.5 mm off the
  /// mold and a flat facet between them bulges further over a curved surface, so a 0.5 mm bound
  /// blanked specks inside attached regions; a full sheet thickness (1 mm) keeps them.
  double max_distance_mm = 1.0;
  /// Densities above this many passes are clamped to it (and warned about): an A'/A that large is a
  /// sheet thinned below a tenth of its thickness, which no amount of ink compensates, and an
  /// unconverged simulation can leave single triangles with ratios in the thousands.
  int max_passes = 8;
  int threads = 2;
};

/// The pattern over the clamped working area. Pixel (0, 0) is the top-left
/// corner seen from above (x right, y up in the machine frame).
struct Pattern {
  int width_px = 0;
  int height_px = 0;
  double dpi = 300.0;
  double x_min_mm = 0.0;              ///< machine x of the left image edge
  double y_max_mm = 0.0;              ///< machine y of the top image edge
  std::vector<float> cmyk;            ///< 4 per pixel, pigment density (> 1: needs passes)
  std::vector<std::uint8_t> covered;  ///< per pixel: 1 lands on the model
  std::vector<float> area_ratio;      ///< per pixel: A'/A of its sheet triangle, 0 outside the sheet
  std::vector<int> triangle;          ///< per pixel: sheet triangle, -1 outside the sheet
  /// 3 per pixel: the texture's RGB (0..255) where the pixel is covered, before any compensation,
  /// so the predicted colour error can compare what the sheet will show with what was asked for.
  std::vector<std::uint8_t> target_rgb;
  int max_passes = 8;  ///< the clamp the densities were held to (PatternOptions::max_passes)
  int passes = 1;
  int wrapped_pixels = 0;  ///< pixels whose UV lay outside [0, 1] and wrapped
  int clamped_pixels = 0;  ///< pixels whose density exceeded PatternOptions::max_passes
  std::vector<std::string> warnings;

  [[nodiscard]] double pixel_mm() const { return 25.4 / dpi; }
  [[nodiscard]] double width_mm() const { return width_px * pixel_mm(); }
  [[nodiscard]] double height_mm() const { return height_px * pixel_mm(); }
  /// Density of channel c (0..3 = C, M, Y, K) of `pixel` printed in `pass`
  /// (1-based): passes fill up in turn, min(1, max(0, d - (pass - 1))).
  [[nodiscard]] float pass_density(std::size_t pixel, int c, int pass) const;
};

/// Naive CMYK of an RGB color (no ICC profile): K = 1 - max(R, G, B).
[[nodiscard]] std::array<double, 4> rgb_to_cmyk(const Eigen::Vector3d& rgb);
/// The RGB a CMYK density (clamped to [0, 1]) looks like, for previews.
[[nodiscard]] Eigen::Vector3d cmyk_to_rgb(const std::array<double, 4>& cmyk);

/// Computes the pattern: rasterizes the rest triangles (each pixel centre gets
/// its triangle and barycentric weights), maps the pixel to the formed sheet,
/// projects it to the nearest mold point, reads that point's UV and the
/// texture color. Blank (white, density 0): pixels outside the sheet, on
/// triangles with a free vertex, nearest to the bed or to faces the loader
/// added to close the model, or farther than max_distance_mm. Densities are
/// clamped to options.max_passes (a warning counts the pixels). Throws
/// InputError for dpi outside [10, 2400] or max_passes < 1.
[[nodiscard]] Pattern compute_pattern(const FormedSheet& formed, const Mold& mold,
                                      const CollisionTarget& target, const PatternTexture& texture,
                                      const PatternOptions& options);

/// UV of `point_mm` on `mold` face `face` (barycentric within the face), or
/// the planar projection when `texture.planar_uv`.
[[nodiscard]] Eigen::Vector2d mold_uv(const Mold& mold, int face, const Eigen::Vector3d& point_mm,
                                      const PatternTexture& texture);

}  // namespace thermoform::sim
