// The one translation unit that includes CGAL's corefinement (heavy to compile).
#include "pockets/vented_model.hpp"

// GCC 12 reports a false maybe-uninitialized inside CGAL's self-intersection
// templates (instantiated here, so the system-header exemption does not apply).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <numbers>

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
MeshT to_cgal(const Positions3& vertices, const Triangles& faces)
{
  MeshT mesh;
  Eigen::Index bad_face = 0;
  if (!add_to_surface_mesh(vertices, faces, mesh, &bad_face)) {
    throw InputError(fmt::format("face {} cannot be added (non-manifold or wrongly oriented)", bad_face));
  }
  return mesh;
}

// A closed prism around the segment a -> b, outward oriented; `phase` turns the
// polygon so its vertices do not line up with the model's edges.
void prism(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius, int segments, double phase,
           Positions3& vertices, Triangles& faces)
{
  const Eigen::Vector3d axis = (b - a).normalized();
  const Eigen::Vector3d helper =
      std::abs(axis.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d u = axis.cross(helper).normalized();
  const Eigen::Vector3d v = axis.cross(u);
  const int n = segments;
  vertices.resize(2 * n + 2, 3);
  for (int i = 0; i < n; ++i) {
    const double t = phase + 2.0 * std::numbers::pi * i / n;
    const Eigen::Vector3d offset = radius * (std::cos(t) * u + std::sin(t) * v);
    vertices.row(i) = (a + offset).transpose();
    vertices.row(n + i) = (b + offset).transpose();
  }
  vertices.row(2 * n) = a.transpose();
  vertices.row(2 * n + 1) = b.transpose();
  faces.resize(4 * n, 3);
  // (u, v, axis) is right-handed, so i -> i+1 runs counter-clockwise seen from b.
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    faces.row(4 * i) << i, j, n + j;
    faces.row(4 * i + 1) << i, n + j, n + i;
    faces.row(4 * i + 2) << n + i, n + j, 2 * n + 1;
    faces.row(4 * i + 3) << j, i, 2 * n;
  }
}

}  // namespace

ChannelSolids vent_channel_solids(const Vent& vent, const MachineProfile& machine, double bottom_z_mm,
                                  int segments)
{
  ChannelSolids solids;
  const Eigen::Vector3d n = vent.normal.normalized();
  const Eigen::Vector3d p = vent.position_mm;
  const double depth = machine.vent_channel_depth_mm;
  const Eigen::Vector3d wide_top = p - depth * n;
  // The narrow channel starts outside the surface and reaches into the wide one,
  // so neither boolean sees faces that merely touch.
  const double overlap = 0.5 * machine.vent_channel_mm / 2.0;
  prism(p + 1.0 * n, wide_top - overlap * n, machine.vent_opening_mm / 2.0, segments, 0.37,
        solids.narrow_vertices, solids.narrow_faces);
  prism(Eigen::Vector3d(wide_top.x(), wide_top.y(), bottom_z_mm - 1.0), wide_top,
        machine.vent_channel_mm / 2.0, segments, 0.11, solids.wide_vertices, solids.wide_faces);
  return solids;
}

VentedModel cut_vent_channels(const Mold& mold, const std::vector<Vent>& vents, const MachineProfile& machine,
                              int segments)
{
  const std::string name = mold.source_path.empty() ? std::string("model") : mold.source_path;
  ExactMesh model;
  try {
    model = to_cgal<ExactMesh>(mold.vertices_mm, mold.faces);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: cannot cut vents: {}", name, e.what()));
  }
  if (!CGAL::is_closed(model) || PMP::does_self_intersect(model) || !PMP::does_bound_a_volume(model)) {
    throw InputError(
        fmt::format("{}: cannot cut vents: the model is not a closed surface without "
                    "self-intersections",
                    name));
  }
  VentedModel result;
  result.model_volume_mm3 = CGAL::to_double(PMP::volume(model));
  const double bottom = mold.vertices_mm.col(2).minCoeff();
  for (const Vent& vent : vents) {
    const ChannelSolids solids = vent_channel_solids(vent, machine, bottom, segments);
    for (const auto& [vertices, faces] : {std::pair{&solids.narrow_vertices, &solids.narrow_faces},
                                          std::pair{&solids.wide_vertices, &solids.wide_faces}}) {
      ExactMesh tool = to_cgal<ExactMesh>(*vertices, *faces);
      if (!PMP::corefine_and_compute_difference(model, tool, model)) {
        throw InputError(fmt::format("{}: the vent channel of air pocket {} cannot be cut (boolean failed)",
                                     name, vent.pocket_id));
      }
    }
  }
  result.vented_volume_mm3 = CGAL::to_double(PMP::volume(model));
  result.mold.placement = mold.placement;
  result.mold.source_path = mold.source_path;
  read_surface_mesh(model, result.mold.vertices_mm, result.mold.faces);
  return result;
}

MeshCheck check_mesh(const Positions3& vertices, const Triangles& faces)
{
  MeshCheck check;
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      ++directed[{faces(f, k), faces(f, (k + 1) % 3)}];
    }
  }
  check.closed = true;
  check.manifold = true;
  for (const auto& [edge, count] : directed) {
    const auto twin = directed.find({edge.second, edge.first});
    const int twins = twin == directed.end() ? 0 : twin->second;
    check.closed = check.closed && twins >= 1;
    check.manifold = check.manifold && count == 1 && twins <= 1;
  }
  if (check.manifold) {
    try {
      const InexactMesh mesh = to_cgal<InexactMesh>(vertices, faces);
      check.manifold = !mesh.is_empty() && CGAL::is_valid_polygon_mesh(mesh);
      check.self_intersecting = PMP::does_self_intersect(mesh);
    } catch (const InputError&) {
      check.manifold = false;  // e.g. a pinched vertex: the halfedge structure refuses the face
    }
  }
  double volume = 0.0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0)).transpose();
    const Eigen::Vector3d b = vertices.row(faces(f, 1)).transpose();
    const Eigen::Vector3d c = vertices.row(faces(f, 2)).transpose();
    volume += a.dot(b.cross(c)) / 6.0;
  }
  check.volume = volume;
  return check;
}

}  // namespace thermoform::sim
