// The kit's CGAL translation unit: the constrained triangulation of the plate and the booleans of the
// spacer and the model's pin holes (heavy to compile, so kept in this one file).
#include "kit/kit_solids.hpp"

// GCC 12 reports a false maybe-uninitialized inside CGAL's templates (as in vented_model.cpp).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <fmt/format.h>

#include <cmath>
#include <list>
#include <map>
#include <memory>

#include "thermoform/sim/errors.hpp"

#include "mesh/cgal_surface_mesh.hpp"

namespace thermoform::sim {
namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using Exact = CGAL::Exact_predicates_exact_constructions_kernel;
using ExactMesh = CGAL::Surface_mesh<Exact::Point_3>;
using Inexact = CGAL::Exact_predicates_inexact_constructions_kernel;
using InexactMesh = CGAL::Surface_mesh<Inexact::Point_3>;

template <typename MeshT>
bool to_cgal(const Solid& solid, MeshT& mesh)
{
  return add_to_surface_mesh(solid.vertices, solid.faces, mesh);
}

Solid from_cgal(const ExactMesh& mesh)
{
  Solid solid;
  read_surface_mesh(mesh, solid.vertices, solid.faces);
  return solid;
}

// The constrained triangulation with a nesting level per face (CGAL's polygon-with-holes example):
// faces at an odd level are inside the region.
struct FaceInfo {
  int nesting = -1;
};
using Vb = CGAL::Triangulation_vertex_base_2<Inexact>;
using Fbi = CGAL::Triangulation_face_base_with_info_2<FaceInfo, Inexact>;
using Fb = CGAL::Constrained_triangulation_face_base_2<Inexact, Fbi>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<Inexact, Tds, CGAL::Exact_predicates_tag>;

void mark_domains(Cdt& cdt, Cdt::Face_handle start, int level, std::list<Cdt::Edge>& border)
{
  if (start->info().nesting != -1) {
    return;
  }
  std::list<Cdt::Face_handle> queue{start};
  while (!queue.empty()) {
    Cdt::Face_handle f = queue.front();
    queue.pop_front();
    if (f->info().nesting != -1) {
      continue;
    }
    f->info().nesting = level;
    for (int i = 0; i < 3; ++i) {
      const Cdt::Edge e(f, i);
      Cdt::Face_handle n = f->neighbor(i);
      if (n->info().nesting == -1) {
        if (cdt.is_constrained(e)) {
          border.push_back(e);
        } else {
          queue.push_back(n);
        }
      }
    }
  }
}

}  // namespace

PlanarRegion triangulate_with_holes(const Polygon2& outer, const std::vector<Polygon2>& holes)
{
  Cdt cdt;
  auto insert = [&](const Polygon2& polygon) {
    for (std::size_t i = 0; i < polygon.size(); ++i) {
      const Eigen::Vector2d& a = polygon[i];
      const Eigen::Vector2d& b = polygon[(i + 1) % polygon.size()];
      cdt.insert_constraint(Inexact::Point_2(a.x(), a.y()), Inexact::Point_2(b.x(), b.y()));
    }
  };
  insert(outer);
  for (const Polygon2& hole : holes) {
    insert(hole);
  }
  std::list<Cdt::Edge> border;
  mark_domains(cdt, cdt.infinite_face(), 0, border);
  while (!border.empty()) {
    const Cdt::Edge e = border.front();
    border.pop_front();
    Cdt::Face_handle n = e.first->neighbor(e.second);
    if (n->info().nesting == -1) {
      mark_domains(cdt, n, e.first->info().nesting + 1, border);
    }
  }
  PlanarRegion region;
  std::map<Cdt::Vertex_handle, int> index;
  std::vector<Eigen::Vector2d> points;
  std::vector<Eigen::Vector3i> triangles;
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    if (f->info().nesting % 2 != 1) {
      continue;
    }
    Eigen::Vector3i t;
    for (int k = 0; k < 3; ++k) {
      auto [it, added] = index.try_emplace(f->vertex(k), static_cast<int>(points.size()));
      if (added) {
        points.emplace_back(f->vertex(k)->point().x(), f->vertex(k)->point().y());
      }
      t[k] = it->second;
    }
    triangles.push_back(t);  // CGAL's faces are counter-clockwise
  }
  region.vertices.resize(static_cast<Eigen::Index>(points.size()), 2);
  for (std::size_t i = 0; i < points.size(); ++i) {
    region.vertices.row(static_cast<Eigen::Index>(i)) = points[i].transpose();
  }
  region.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    region.triangles.row(static_cast<Eigen::Index>(i)) = triangles[i].transpose();
  }
  return region;
}

Solid boolean_kit_part(const Solid& solid, const std::vector<Solid>& subtract, const std::vector<Solid>& add,
                       const char* what)
{
  ExactMesh mesh;
  if (!to_cgal(solid, mesh) || !CGAL::is_closed(mesh) || PMP::does_self_intersect(mesh) ||
      !PMP::does_bound_a_volume(mesh)) {
    throw InputError(fmt::format("{}: not a closed surface without self-intersections, cannot cut it", what));
  }
  for (const auto& [tools, subtracting] : {std::pair{&subtract, true}, std::pair{&add, false}}) {
    for (const Solid& tool_solid : *tools) {
      ExactMesh tool;
      if (!to_cgal(tool_solid, tool)) {
        throw InputError(fmt::format("{}: a tool solid is not a manifold mesh", what));
      }
      const bool ok = subtracting ? PMP::corefine_and_compute_difference(mesh, tool, mesh)
                                  : PMP::corefine_and_compute_union(mesh, tool, mesh);
      if (!ok) {
        throw InputError(fmt::format("{}: a boolean failed", what));
      }
    }
  }
  return from_cgal(mesh);
}

struct InsideTest::Impl {
  using Primitive = CGAL::AABB_face_graph_triangle_primitive<InexactMesh>;
  using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Inexact, Primitive>>;
  InexactMesh mesh;
  std::unique_ptr<CGAL::Side_of_triangle_mesh<InexactMesh, Inexact>> side;
};

InsideTest::InsideTest(const Solid& solid) : impl_(std::make_unique<Impl>())
{
  if (!to_cgal(solid, impl_->mesh)) {
    throw InputError("inside test: not a manifold mesh");
  }
  impl_->side = std::make_unique<CGAL::Side_of_triangle_mesh<InexactMesh, Inexact>>(impl_->mesh);
}

InsideTest::~InsideTest() = default;

bool InsideTest::inside(const Eigen::Vector3d& p) const
{
  return (*impl_->side)(Inexact::Point_3(p.x(), p.y(), p.z())) == CGAL::ON_BOUNDED_SIDE;
}

}  // namespace thermoform::sim
