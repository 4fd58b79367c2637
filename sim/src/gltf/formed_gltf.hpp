#pragma once
// DIR/formed.glb: the formed, coloured sheet and the model as glTF 2.0 binary (tinygltf), so the
// result opens in any 3D viewer or web page. glTF's frame: metres, +Y up; machine (x, y, z) mm is
// written as (x, z, -y) / 1000.

#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"

#include "forming/formed_sheet.hpp"
#include "render/offscreen_renderer.hpp"

namespace thermoform::sim {

/// Writes `path` (through a temporary file): mesh 0 "formed sheet" (every sheet vertex at its formed
/// position, UVs by rest position over `sheet_image`, which is embedded as PNG, spanning the rest
/// box [`rest_low_mm`, `rest_high_mm`] with row 0 at the top), mesh 1 "model" (the mold, grey).
/// Throws std::runtime_error naming `path` when it cannot be written.
void write_formed_glb(const std::string& path, const FormedSheet& formed, const RgbImage& sheet_image,
                      const Eigen::Vector2d& rest_low_mm, const Eigen::Vector2d& rest_high_mm,
                      const Mold& mold);

/// `image` as PNG bytes in memory (cairo). Throws std::runtime_error when cairo cannot encode it.
[[nodiscard]] std::vector<unsigned char> encode_png(const RgbImage& image);

/// The UV of a rest point over the image spanning [`rest_low_mm`, `rest_high_mm`]: u to the right,
/// v down from the top edge (glTF's and OpenGL-upload convention of row 0 first).
[[nodiscard]] Eigen::Vector2d rest_uv(const Eigen::Vector2d& rest_mm, const Eigen::Vector2d& rest_low_mm,
                                      const Eigen::Vector2d& rest_high_mm);

}  // namespace thermoform::sim
