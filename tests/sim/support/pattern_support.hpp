#pragma once
// Fixtures for the air-pocket, vent and pattern tests: a flat grid sheet, a
// scripted forming that attaches vertices by depth, and a brute-force mold
// distance that needs no acceleration structure.

#include <functional>
#include <vector>

#include "thermoform/sim/geometry.hpp"

#include "distance/collision_target.hpp"
#include "forming/formed_sheet.hpp"
#include "forming/step_observer.hpp"

namespace thermoform::sim::testing {

/// A square sheet of side `side_mm` centred on the origin, `cells` x `cells`
/// squares each split into two triangles; the outer ring of vertices is clamped.
SheetMesh grid_sheet(double side_mm, int cells);

/// Scripted vacuum stage over a mold whose surface is z = -depth(x, y) (depth
/// >= 0): every free vertex attaches, at its final depth, at step
/// 1 + floor(depth / depth_per_step_mm); until then it sinks as a flat front,
/// z = -(step - 1) * depth_per_step_mm. Calls
/// `observer` once per step and returns the formed sheet.
FormedSheet scripted_forming(const SheetMesh& sheet, const std::function<double(double, double)>& depth_mm,
                             double depth_per_step_mm, StepObserver& observer);

/// Barycentric weights of `q` in the 2D triangle abc (sum 1; all >= 0 inside).
Eigen::Vector3d barycentric(const Eigen::Vector2d& q, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                            const Eigen::Vector2d& c);

/// Nearest point on a triangle mesh by testing every triangle, plus the bed
/// plane z = 0 (mold_face -1) outside the mold. Inside/outside by the normal of
/// the nearest face. Only for small test meshes.
class BruteForceMold : public CollisionTarget {
 public:
  BruteForceMold(Positions3 vertices_mm, Triangles faces, bool with_bed = true);
  [[nodiscard]] SurfaceSample nearest(const Eigen::Vector3d& point_mm) const override;

 private:
  Positions3 vertices_;
  Triangles faces_;
  bool with_bed_;
};

/// A closed axis-aligned box mold [x0,x1]x[y0,y1]x[0,height], outward normals.
Mold box_mold(double x0, double x1, double y0, double y1, double height_mm);

/// A closed truncated cone standing on the bed: bottom radius, top radius,
/// height, `segments` around; UVs are the top-view projection of the
/// footprint square [-bottom, bottom]^2 onto [0,1]^2.
Mold truncated_cone_mold(double bottom_radius_mm, double top_radius_mm, double height_mm, int segments);

}  // namespace thermoform::sim::testing
