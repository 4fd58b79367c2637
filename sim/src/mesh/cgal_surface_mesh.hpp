#pragma once
// Our meshes into and out of CGAL's Surface_mesh, for the translation units that use CGAL (the
// vented model, the kit's solids). It pulls in CGAL's headers: include it only there.

#include <CGAL/Surface_mesh.h>

#include <map>
#include <vector>

#include "thermoform/sim/geometry.hpp"

#include "mesh/canonical_order.hpp"

namespace thermoform::sim {

/// Adds `vertices` and `faces` to `mesh`. False where a face cannot be added (non-manifold or
/// wrongly oriented; the mesh is then partly built), with its index in `bad_face`.
template <typename MeshT>
bool add_to_surface_mesh(const Positions3& vertices, const Triangles& faces, MeshT& mesh,
                         Eigen::Index* bad_face = nullptr)
{
  using Point = typename MeshT::Point;
  std::vector<typename MeshT::Vertex_index> index;
  index.reserve(static_cast<std::size_t>(vertices.rows()));
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    index.push_back(mesh.add_vertex(Point(vertices(v, 0), vertices(v, 1), vertices(v, 2))));
  }
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    if (mesh.add_face(index[faces(f, 0)], index[faces(f, 1)], index[faces(f, 2)]) == MeshT::null_face()) {
      if (bad_face != nullptr) {
        *bad_face = f;
      }
      return false;
    }
  }
  return true;
}

/// The mesh's vertices (rounded to doubles) and faces, in the canonical order: the order CGAL
/// leaves them in can change between runs.
template <typename MeshT>
void read_surface_mesh(const MeshT& mesh, Positions3& vertices, Triangles& faces)
{
  std::map<typename MeshT::Vertex_index, int> index;
  vertices.resize(static_cast<Eigen::Index>(mesh.number_of_vertices()), 3);
  int next = 0;
  for (auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    vertices.row(next) << CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z());
    index[v] = next++;
  }
  faces.resize(static_cast<Eigen::Index>(mesh.number_of_faces()), 3);
  int row = 0;
  for (auto f : mesh.faces()) {
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      faces(row, k++) = index.at(v);
    }
    ++row;
  }
  put_in_canonical_order(vertices, faces);
}

}  // namespace thermoform::sim
