#pragma once
// The flat sheet mesh: the working area (the clamped boundary) triangulated.

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim {

/// Triangulates the rectangle [-x/2, x/2] x [-y/2, y/2] (mm) as a regular grid
/// whose cells are split along alternating diagonals, so every triangle is a
/// right triangle with angles close to 45/45/90 (>= 30 deg for any rectangle
/// whose side ratio the grid can follow) and area <= `max_triangle_area_mm2`.
/// Boundary vertices are marked clamped. Throws InputError for non-positive or
/// non-finite sizes, or more than 4 million triangles.
[[nodiscard]] SheetMesh make_sheet_mesh(double width_x_mm, double width_y_mm, double max_triangle_area_mm2);

/// The smallest triangle angle of `mesh` (degrees) and the largest area (mm^2).
struct MeshQuality {
  double min_angle_deg = 0.0;
  double max_area_mm2 = 0.0;
};
[[nodiscard]] MeshQuality mesh_quality(const SheetMesh& mesh);

}  // namespace thermoform::sim
