#pragma once
// Rendering triangle meshes to images with Mesa's off-screen OpenGL (OSMesa, llvmpipe): headless, no
// display or GPU. Orthographic views, so a length across the view has one scale in px/mm.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim {

/// An RGB8 image, row 0 at the top.
struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3

  [[nodiscard]] Eigen::Vector3d at(int x, int y) const;  ///< RGB in [0, 1]
};

/// One mesh to draw: vertices with a colour each, and optionally texture coordinates into `texture`
/// (the colour then multiplies the texture). Lit from the viewer's side, both faces.
struct RenderMesh {
  Positions3 vertices_mm;
  Triangles triangles;
  std::vector<Eigen::Vector3f> vertex_rgb;  ///< per vertex; empty: white
  Positions2 uv;                            ///< per vertex, (0, 0) = top-left of `texture`; empty: none
  const RgbImage* texture = nullptr;
};

/// A camera direction: the view looks at the scene from `azimuth_deg` (0: from -y, the operator's
/// side; 90: from +x) and `elevation_deg` above the bed (90: straight down, x right and y up).
struct View {
  std::string name;
  double azimuth_deg = 0.0;
  double elevation_deg = 90.0;
};

/// The top view and the two obliques every picture of the formed result uses.
[[nodiscard]] std::vector<View> standard_views();

/// Renders each scene of `scenes` (a list of meshes) from each of `views` into `size_px` x `size_px`
/// images on `background`, all with the same orthographic scale, framing the box [`low_mm`,
/// `high_mm`]: result[scene][view]. One OpenGL context for all (llvmpipe compiles its shaders once per
/// context). Textures are sampled linearly without mipmaps (generating them costs more than the
/// render): pass textures near the size they appear at. `*px_per_mm` (if given) gets the scale.
/// Throws std::runtime_error when no OSMesa context can be made.
[[nodiscard]] std::vector<std::vector<RgbImage>> render_scenes(
    const std::vector<std::vector<RenderMesh>>& scenes, const std::vector<View>& views,
    const Eigen::Vector3d& low_mm, const Eigen::Vector3d& high_mm, int size_px,
    const Eigen::Vector3d& background, double* px_per_mm = nullptr);

}  // namespace thermoform::sim
