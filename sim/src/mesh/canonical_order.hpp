#pragma once
// One order of a triangle mesh's vertices and faces that depends on its geometry alone. CGAL's
// corefinement emits the same triangles of a vented model in an order that changes between runs
// (about one run in ten); put in this order, the same model gives the same file.

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim {

/// Sorts the vertices by (x, y, z), renumbers the faces, starts each face at its lowest vertex
/// (keeping its orientation) and sorts the faces. Vertices at the same point keep their order.
void put_in_canonical_order(Positions3& vertices, Triangles& faces);

}  // namespace thermoform::sim
