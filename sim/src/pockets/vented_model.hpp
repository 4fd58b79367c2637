#pragma once
// The model to 3D-print: the input with the vent channels cut out by a
// robust mesh boolean (CGAL Polygon_mesh_processing corefinement).

#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"

#include "pockets/vents.hpp"

namespace thermoform::sim {

/// The vented model: a closed mold in the machine frame with the input's
/// placement, so writing it with to_model_coordinates gives the input's own
/// coordinates and units.
struct VentedModel {
  Mold mold;
  double model_volume_mm3 = 0.0;   ///< of the input
  double vented_volume_mm3 = 0.0;  ///< of the result
};

/// The channel solids of one vent, machine frame (mm): the narrow channel
/// (diameter vent_opening_mm) from 1 mm outside the surface along -normal to
/// vent_channel_depth_mm below it, and the wide channel (vent_channel_mm)
/// from there straight down to 1 mm below the mold's lowest point. Each is a
/// closed `segments`-gon prism, outward oriented.
struct ChannelSolids {
  Positions3 narrow_vertices;
  Triangles narrow_faces;
  Positions3 wide_vertices;
  Triangles wide_faces;
};
[[nodiscard]] ChannelSolids vent_channel_solids(const Vent& vent, const MachineProfile& machine,
                                                double bottom_z_mm, int segments = 24);

/// Subtracts every vent's channels from `mold` (whose closing faces are kept:
/// the result is closed). The result has no UVs and no closing-face marker.
/// Throws InputError naming the model if the mold is not a closed surface
/// without self-intersections, or if a boolean fails.
[[nodiscard]] VentedModel cut_vent_channels(const Mold& mold, const std::vector<Vent>& vents,
                                            const MachineProfile& machine, int segments = 24);

/// What a slicer needs of a mesh.
struct MeshCheck {
  bool closed = false;             ///< every edge has two faces
  bool manifold = false;           ///< no edge with more than two faces, no pinched vertex
  bool self_intersecting = false;  ///< some pair of faces intersects
  double volume = 0.0;             ///< enclosed volume (by the divergence theorem)
};
[[nodiscard]] MeshCheck check_mesh(const Positions3& vertices, const Triangles& faces);

}  // namespace thermoform::sim
