#pragma once
// Solids for the kit: closed triangle meshes, their booleans and an inside test (CGAL, in one
// translation unit, kit_solids.cpp), and the planar regions they are extruded from.

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim {

/// A closed, outward oriented triangle mesh in mm.
struct Solid {
  Positions3 vertices;
  Triangles faces;
};

/// A triangulated planar region (holes allowed): triangles counter-clockwise seen from above.
struct PlanarRegion {
  Positions2 vertices;
  Triangles triangles;
};

/// A closed polygon, counter-clockwise or clockwise, without repeating its first vertex.
using Polygon2 = std::vector<Eigen::Vector2d>;

/// Triangulates the region inside `outer` and outside every polygon of `holes` (constrained Delaunay,
/// CGAL). The holes must lie inside `outer` and not touch each other or it.
[[nodiscard]] PlanarRegion triangulate_with_holes(const Polygon2& outer, const std::vector<Polygon2>& holes);

/// The region extruded from z0 to z1 (> z0): its triangles on top, reversed below, a wall along every
/// boundary edge. Closed and outward oriented when the region is an edge-manifold triangulation.
[[nodiscard]] Solid extrude(const PlanarRegion& region, double z0, double z1);

/// A vertical prism of `segments` sides around (x, y) from z0 to z1. `circumscribed`: the polygon's
/// edges touch the circle of `radius` (a hole at least that wide), else its corners do (a pin at most
/// that wide).
[[nodiscard]] Solid vertical_cylinder(const Eigen::Vector2d& centre, double radius, double z0, double z1,
                                      bool circumscribed, int segments = 24);

/// A box with horizontal rectangle from a to b of `width`, from z0 to z1, with round ends (prisms of
/// radius width/2 at a and b are added by the caller when needed).
[[nodiscard]] Solid horizontal_slot(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double width,
                                    double z0, double z1);

/// `solid` minus every tool, then plus every addition (CGAL corefinement, exact kernel). Throws InputError
/// naming `what` when a boolean fails or the input is not a closed solid.
[[nodiscard]] Solid boolean_kit_part(const Solid& solid, const std::vector<Solid>& subtract,
                                     const std::vector<Solid>& add, const char* what);

/// Whether p lies strictly inside the closed `solid` (CGAL's side-of-triangle-mesh). Build once per solid.
class InsideTest {
 public:
  explicit InsideTest(const Solid& solid);
  ~InsideTest();
  InsideTest(const InsideTest&) = delete;
  InsideTest& operator=(const InsideTest&) = delete;
  [[nodiscard]] bool inside(const Eigen::Vector3d& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace thermoform::sim
