#pragma once
// Internal: a model as read from a file, before validation and placement.

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace thermoform::sim::detail {

struct MeshSoup {
  std::vector<Eigen::Vector3d> positions;
  std::vector<std::array<int, 3>> triangles;
  /// Per corner UVs (3 per triangle) or empty when the file has none.
  std::vector<Eigen::Vector2f> corner_uv;
  /// Per triangle material index into `material_textures`, -1 without a material.
  std::vector<int> triangle_material;
  /// Resolved texture file per material (empty string: the material has no map_Kd).
  std::vector<std::string> material_textures;
  std::vector<std::string> notes;
};

/// Reads `path` by extension; throws InputError "<file>: <problem>".
MeshSoup read_mesh_file(const std::string& path);

}  // namespace thermoform::sim::detail

namespace thermoform::sim {
struct Mold;
struct MoldLoadOptions;
struct MachineProfile;
}  // namespace thermoform::sim

namespace thermoform::sim::detail {
/// Validates, closes, scales and places a soup (the body of load_mold and place_mold).
Mold build_mold(MeshSoup soup, const MoldLoadOptions& options, const MachineProfile& machine,
                const std::string& source_name);
}  // namespace thermoform::sim::detail
