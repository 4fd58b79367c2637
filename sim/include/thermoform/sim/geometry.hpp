#pragma once
// Shared geometric vocabulary of the simulation. All lengths in mm, in the
// machine frame: the working area is centred on x = y = 0, the bed is z = 0,
// z points up.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace thermoform::sim {

using Positions3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Positions2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// How the model's own coordinates map to the machine frame:
/// machine = scale * rotation * model + offset_mm (rotation handles --up y).
struct Placement {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double scale = 1.0;  ///< model units -> mm, including --units and --fit-mm
  Eigen::Vector3d offset_mm = Eigen::Vector3d::Zero();
  std::string units = "mm";  ///< the unit the model's coordinates were read in (--units or the format's)
  char up = 'z';             ///< the model's up axis as read: 'z' or 'y' (--up or the format's)

  [[nodiscard]] Eigen::Vector3d to_machine(const Eigen::Vector3d& model) const
  {
    return scale * (rotation * model) + offset_mm;
  }
  [[nodiscard]] Eigen::Vector3d to_model(const Eigen::Vector3d& machine_mm) const
  {
    return rotation.transpose() * ((machine_mm - offset_mm) / scale);
  }
};

/// The mold: the model as placed on the bed, a closed genus-0 triangle surface.
struct Mold {
  Positions3 vertices_mm;  ///< machine frame
  Triangles faces;         ///< counter-clockwise seen from outside
  /// Per face corner UVs (rows 3*f .. 3*f+2), empty when the model has none.
  Positions2 corner_uv;
  std::string texture_path;  ///< resolved texture from the model's material, empty if none
  /// The encoded texture (PNG or JPEG) when the model file embeds it (glTF); texture_path then names it
  /// ("model.glb#image0") and is no file.
  std::vector<std::uint8_t> texture_bytes;
  Placement placement;
  std::string source_path;
  int closing_faces_begin = -1;    ///< faces from here on were added to close an open boundary (-1: none)
  std::vector<std::string> notes;  ///< what loading did to the input, for the plan's warnings
};

/// The flat sheet mesh at rest: the working area (the clamped boundary) triangulated.
struct SheetMesh {
  Positions2 rest_mm;         ///< flat positions in the machine frame's x-y
  Triangles triangles;        ///< counter-clockwise seen from above
  std::vector<char> clamped;  ///< per vertex: 1 on the clip boundary (fixed)
};

}  // namespace thermoform::sim
