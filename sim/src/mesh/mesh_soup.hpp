#pragma once
// Internal: a model as read from a file, before validation and placement.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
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
  /// Encoded images (PNG or JPEG) stored inside the model file (glTF), by the name `material_textures`
  /// gives them ("model.glb#image0"); textures in files of their own are named by their path instead.
  std::map<std::string, std::vector<std::uint8_t>> embedded_textures;
  /// The format's convention, used when the user gives no --units / --up.
  std::string units = "mm";
  char up = 'z';
  std::vector<std::string> notes;
};

/// Reads `path` by extension; throws InputError "<file>: <problem>".
MeshSoup read_mesh_file(const std::string& path);

/// The whole content of the model file `path`; throws InputError "<file>: cannot read the file".
std::string read_model_bytes(const std::filesystem::path& path);

/// Reads a glTF 2.0 file (`binary`: .glb, else .gltf with its external files), in the file's frame
/// (metres, +Y up; node transforms applied); gltf_model_file.cpp. Throws InputError "<file>: <problem>".
MeshSoup read_gltf_file(const std::filesystem::path& path, bool binary);

/// Reads a 3MF package in its unit attribute's unit, +Z up (build item and component transforms
/// applied); threemf_model_file.cpp. Throws InputError "<file>: <problem>".
MeshSoup read_3mf_file(const std::filesystem::path& path);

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
