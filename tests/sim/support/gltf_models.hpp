#pragma once
// Small glTF 2.0 models written with tinygltf for the glTF reader's tests: a mesh in glTF's own frame
// (metres, +Y up), one vertex per triangle corner, textured by a 1 x 2 image whose top row is red and
// bottom row blue (so a reader that forgets glTF's top-left UV origin swaps the colours).

#include <tiny_gltf.h>

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim::testing {

/// glTF UVs (origin top-left) of the image's red row and blue row.
inline constexpr float kRedV = 0.25f;
inline constexpr float kBlueV = 0.75f;

/// The 1 x 2 PNG: red on top, blue below.
std::vector<unsigned char> red_over_blue_png();

/// A model of one mesh with one primitive (`vertices_m` in metres, glTF frame; counter-clockwise from
/// outside) under a node with `node_scale`; each corner's UV is red when its face's normal points up
/// (+Y) and blue otherwise. The texture is embedded through a buffer view.
tinygltf::Model textured_gltf(const Positions3& vertices_m, const Triangles& faces,
                              const Eigen::Vector3d& node_scale = Eigen::Vector3d::Ones());

/// A box [-sx/2, sx/2] x [0, sy] x [-sz/2, sz/2] in metres, +Y up (12 triangles).
void gltf_box(double sx, double sy, double sz, Positions3& vertices_m, Triangles& faces);

/// A mold (machine mm, z up) as glTF coordinates: (x, z, -y) / 1000, the formed.glb writer's frame.
Positions3 machine_mm_to_gltf(const Positions3& vertices_mm);

/// The cone the plan-format tests form on the small machine (40 x 40 mm working area; support/
/// small_machine.hpp): 8 mm base radius, 4 mm top radius, 7 mm tall.
Mold small_machine_cone();

/// `mold` (machine mm, z up) as a textured .glb at `path` (glTF's metres, +Y up); returns `path`.
std::filesystem::path write_textured_glb(const Mold& mold, const std::filesystem::path& path);

/// The same colouring as OBJ: `vertices_mm` (z up) as DIR/NAME.obj with NAME.mtl and the PNG beside it
/// (OBJ's v-up UVs); returns the .obj's path.
std::filesystem::path write_textured_obj(const std::filesystem::path& dir, const std::string& name,
                                         const Positions3& vertices_mm, const Triangles& faces);

/// Writes `model` as .glb (`binary`) or .gltf with its buffers inline; images keep their uri or buffer
/// view as set (nothing is re-encoded).
void write_gltf(const tinygltf::Model& model, const std::filesystem::path& path, bool binary);

}  // namespace thermoform::sim::testing
