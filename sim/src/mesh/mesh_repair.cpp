// Validation, closing and placement of a model: everything between "triangles from a file"
// and "a closed, outward-oriented genus-0 mold standing centred on the bed".

#include <fmt/format.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <numeric>
#include <system_error>
#include <unordered_map>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"

#include "mesh/mesh_soup.hpp"
#include "mesh/mold_loader.hpp"

namespace thermoform::sim {
namespace {

using detail::MeshSoup;

struct PositionHash {
  std::size_t operator()(const Eigen::Vector3d& p) const noexcept
  {
    std::size_t h = 1469598103934665603ull;
    for (int i = 0; i < 3; ++i) {
      double v = p[i] == 0.0 ? 0.0 : p[i];  // +0 and -0 weld
      std::uint64_t bits = 0;
      std::memcpy(&bits, &v, sizeof bits);
      h = (h ^ bits) * 1099511628211ull;
    }
    return h;
  }
};
struct PositionEqual {
  bool operator()(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const noexcept { return a == b; }
};

std::uint64_t edge_key(int a, int b)
{
  const auto lo = static_cast<std::uint32_t>(std::min(a, b));
  const auto hi = static_cast<std::uint32_t>(std::max(a, b));
  return (static_cast<std::uint64_t>(lo) << 32) | hi;
}

/// Faces around each undirected edge, with the direction the face traverses it.
struct EdgeUse {
  int face;
  int from;
};

class Topology {
 public:
  explicit Topology(const std::vector<std::array<int, 3>>& triangles)
  {
    edges_.reserve(triangles.size() * 2);
    for (int f = 0; f < static_cast<int>(triangles.size()); ++f) {
      const auto& t = triangles[static_cast<std::size_t>(f)];
      for (int k = 0; k < 3; ++k) {
        edges_[edge_key(t[k], t[(k + 1) % 3])].push_back({f, t[k]});
      }
    }
  }
  const std::unordered_map<std::uint64_t, std::vector<EdgeUse>>& edges() const { return edges_; }

 private:
  std::unordered_map<std::uint64_t, std::vector<EdgeUse>> edges_;
};

struct UnionFind {
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x)
  {
    while (parent[static_cast<std::size_t>(x)] != x) {
      parent[static_cast<std::size_t>(x)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      x = parent[static_cast<std::size_t>(x)];
    }
    return x;
  }
  void unite(int a, int b) { parent[static_cast<std::size_t>(find(a))] = find(b); }
  std::vector<int> parent;
};

/// The working mesh: positions, triangles and per-corner UVs kept in step.
struct WorkMesh {
  std::vector<Eigen::Vector3d> positions;
  std::vector<int> original_index;  // per vertex, its index in the file (for messages)
  std::vector<std::array<int, 3>> triangles;
  std::vector<Eigen::Vector2f> corner_uv;  // empty or 3 per triangle
  std::vector<int> triangle_material;

  void flip(std::size_t f)
  {
    std::swap(triangles[f][1], triangles[f][2]);
    if (!corner_uv.empty()) {
      std::swap(corner_uv[3 * f + 1], corner_uv[3 * f + 2]);
    }
  }
};

/// Welds identical positions, drops triangles that collapse to an edge or point and unused vertices.
WorkMesh weld(MeshSoup& soup, const std::string& name, std::vector<std::string>& notes)
{
  WorkMesh mesh;
  const auto vertex_count = soup.positions.size();
  for (std::size_t v = 0; v < vertex_count; ++v) {
    if (!soup.positions[v].allFinite()) {
      throw InputError(fmt::format("{}: vertex {} has a NaN or infinite coordinate", name, v));
    }
  }
  std::unordered_map<Eigen::Vector3d, int, PositionHash, PositionEqual> index_of;
  std::vector<int> welded(vertex_count, -1);
  auto map_vertex = [&](int v) {
    if (welded[static_cast<std::size_t>(v)] < 0) {
      const auto& p = soup.positions[static_cast<std::size_t>(v)];
      auto [it, inserted] = index_of.try_emplace(p, static_cast<int>(mesh.positions.size()));
      if (inserted) {
        mesh.positions.push_back(p);
        mesh.original_index.push_back(v);
      }
      welded[static_cast<std::size_t>(v)] = it->second;
    }
    return welded[static_cast<std::size_t>(v)];
  };
  const bool with_uv = soup.corner_uv.size() == 3 * soup.triangles.size();
  std::size_t collapsed = 0;
  for (std::size_t f = 0; f < soup.triangles.size(); ++f) {
    std::array<int, 3> t{};
    for (int k = 0; k < 3; ++k) {
      const int v = soup.triangles[f][static_cast<std::size_t>(k)];
      if (v < 0 || static_cast<std::size_t>(v) >= vertex_count) {
        throw InputError(fmt::format("{}: triangle {} refers to vertex {} of {}", name, f, v, vertex_count));
      }
      t[static_cast<std::size_t>(k)] = map_vertex(v);
    }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++collapsed;
      continue;
    }
    mesh.triangles.push_back(t);
    mesh.triangle_material.push_back(f < soup.triangle_material.size() ? soup.triangle_material[f] : -1);
    if (with_uv) {
      for (int k = 0; k < 3; ++k) {
        mesh.corner_uv.push_back(soup.corner_uv[3 * f + static_cast<std::size_t>(k)]);
      }
    }
  }
  if (collapsed > 0) {
    notes.push_back(fmt::format("dropped {} triangles with repeated corners", collapsed));
  }
  return mesh;
}

void check_manifold(const WorkMesh& mesh, const Topology& topology, const std::string& name)
{
  std::size_t bad_edges = 0;
  int first_vertex = -1;
  for (const auto& [key, uses] : topology.edges()) {
    if (uses.size() > 2) {
      const int v = static_cast<int>(key >> 32);
      if (bad_edges == 0 || mesh.original_index[static_cast<std::size_t>(v)] < first_vertex) {
        first_vertex = mesh.original_index[static_cast<std::size_t>(v)];
      }
      ++bad_edges;
    }
  }
  if (bad_edges > 0) {
    throw InputError(
        fmt::format("{}: {} non-manifold edge{} (first at vertex {}): more than two triangles share an edge",
                    name, bad_edges, bad_edges == 1 ? "" : "s", first_vertex));
  }
  // A vertex where two surface sheets touch (a "bowtie") has its triangles in more than one fan.
  std::vector<std::vector<int>> faces_of(mesh.positions.size());
  for (int f = 0; f < static_cast<int>(mesh.triangles.size()); ++f) {
    for (int v : mesh.triangles[static_cast<std::size_t>(f)]) {
      faces_of[static_cast<std::size_t>(v)].push_back(f);
    }
  }
  std::size_t bad_vertices = 0;
  int first_bad = -1;
  for (std::size_t v = 0; v < faces_of.size(); ++v) {
    const auto& faces = faces_of[v];
    if (faces.size() < 2) {
      continue;
    }
    UnionFind fans(faces.size());
    std::map<int, int> first_face_with_neighbour;
    for (std::size_t i = 0; i < faces.size(); ++i) {
      for (int u : mesh.triangles[static_cast<std::size_t>(faces[i])]) {
        if (u == static_cast<int>(v)) {
          continue;
        }
        auto [it, inserted] = first_face_with_neighbour.try_emplace(u, static_cast<int>(i));
        if (!inserted) {
          fans.unite(it->second, static_cast<int>(i));
        }
      }
    }
    int groups = 0;
    for (std::size_t i = 0; i < faces.size(); ++i) {
      groups += fans.find(static_cast<int>(i)) == static_cast<int>(i) ? 1 : 0;
    }
    if (groups > 1) {
      if (bad_vertices == 0 || mesh.original_index[v] < first_bad) {
        first_bad = mesh.original_index[v];
      }
      ++bad_vertices;
    }
  }
  if (bad_vertices > 0) {
    throw InputError(
        fmt::format("{}: {} non-manifold vertex{} (surfaces touching at a point; first is vertex {})", name,
                    bad_vertices, bad_vertices == 1 ? "" : "es", first_bad));
  }
}

/// Makes neighbouring triangles traverse their shared edge in opposite directions.
/// Returns the number of triangles flipped.
std::size_t orient_consistently(WorkMesh& mesh, const std::string& name)
{
  const Topology topology(mesh.triangles);
  const std::size_t n = mesh.triangles.size();
  std::vector<std::vector<int>> neighbours(n);
  for (const auto& [key, uses] : topology.edges()) {
    if (uses.size() == 2) {
      neighbours[static_cast<std::size_t>(uses[0].face)].push_back(uses[1].face);
      neighbours[static_cast<std::size_t>(uses[1].face)].push_back(uses[0].face);
    }
  }
  auto traverses = [&](int f, int a, int b) {
    const auto& t = mesh.triangles[static_cast<std::size_t>(f)];
    for (int k = 0; k < 3; ++k) {
      if (t[static_cast<std::size_t>(k)] == a && t[static_cast<std::size_t>((k + 1) % 3)] == b) {
        return true;
      }
    }
    return false;
  };
  std::vector<char> visited(n, 0);
  std::vector<int> stack;
  std::size_t flipped = 0;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (visited[seed]) {
      continue;
    }
    visited[seed] = 1;
    stack.push_back(static_cast<int>(seed));
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      const auto t = mesh.triangles[static_cast<std::size_t>(f)];
      for (int g : neighbours[static_cast<std::size_t>(f)]) {
        for (int k = 0; k < 3; ++k) {
          const int a = t[static_cast<std::size_t>(k)];
          const int b = t[static_cast<std::size_t>((k + 1) % 3)];
          const bool shares = traverses(g, a, b) || traverses(g, b, a);
          if (!shares) {
            continue;
          }
          const bool same_direction = traverses(g, a, b);
          if (!visited[static_cast<std::size_t>(g)]) {
            if (same_direction) {
              mesh.flip(static_cast<std::size_t>(g));
              ++flipped;
            }
            visited[static_cast<std::size_t>(g)] = 1;
            stack.push_back(g);
          } else if (same_direction) {
            throw InputError(fmt::format("{}: the surface is not orientable (like a Moebius strip)", name));
          }
        }
      }
    }
  }
  return flipped;
}

/// Boundary loops as vertex sequences, each following the direction its triangles traverse it.
std::vector<std::vector<int>> boundary_loops(const WorkMesh& mesh)
{
  const Topology topology(mesh.triangles);
  std::unordered_map<int, int> next;
  for (const auto& [key, uses] : topology.edges()) {
    if (uses.size() == 1) {
      const int a = uses[0].from;
      const int b = static_cast<int>(key >> 32) == a ? static_cast<int>(key & 0xffffffffu)
                                                     : static_cast<int>(key >> 32);
      next[a] = b;
    }
  }
  std::vector<std::vector<int>> loops;
  std::vector<int> starts;
  for (const auto& [from, to] : next) {
    starts.push_back(from);
  }
  std::sort(starts.begin(), starts.end());
  std::unordered_map<int, char> used;
  for (int start : starts) {
    if (used[start]) {
      continue;
    }
    std::vector<int> loop;
    int v = start;
    while (!used[v]) {
      used[v] = 1;
      loop.push_back(v);
      const auto it = next.find(v);
      if (it == next.end()) {
        break;
      }
      v = it->second;
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

/// Ear clipping of a simple polygon in the plane; returns triangles as indices into `polygon`,
/// each with the polygon's winding. Empty if the polygon is not simple enough to clip.
std::vector<std::array<int, 3>> ear_clip(const std::vector<Eigen::Vector2d>& polygon)
{
  const int n = static_cast<int>(polygon.size());
  std::vector<std::array<int, 3>> out;
  if (n < 3) {
    return out;
  }
  double area2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const auto& a = polygon[static_cast<std::size_t>(i)];
    const auto& b = polygon[static_cast<std::size_t>((i + 1) % n)];
    area2 += a.x() * b.y() - b.x() * a.y();
  }
  const double orientation = area2 >= 0.0 ? 1.0 : -1.0;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<int> ring(static_cast<std::size_t>(n));
  std::iota(ring.begin(), ring.end(), 0);
  std::size_t guard = 0;
  std::size_t i = 0;
  while (ring.size() > 3) {
    if (guard > ring.size()) {
      return {};
    }
    const std::size_t m = ring.size();
    const int ia = ring[(i + m - 1) % m];
    const int ib = ring[i % m];
    const int ic = ring[(i + 1) % m];
    const auto& a = polygon[static_cast<std::size_t>(ia)];
    const auto& b = polygon[static_cast<std::size_t>(ib)];
    const auto& c = polygon[static_cast<std::size_t>(ic)];
    bool ear = orientation * cross(a, b, c) > 0.0;
    for (std::size_t j = 0; ear && j < m; ++j) {
      const int ip = ring[j];
      if (ip == ia || ip == ib || ip == ic) {
        continue;
      }
      const auto& p = polygon[static_cast<std::size_t>(ip)];
      if (p == a || p == b || p == c) {
        continue;
      }
      const bool inside = orientation * cross(a, b, p) >= 0.0 && orientation * cross(b, c, p) >= 0.0 &&
                          orientation * cross(c, a, p) >= 0.0;
      ear = !inside;
    }
    if (ear) {
      out.push_back({ia, ib, ic});
      ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(i % m));
      guard = 0;
      i = i % ring.size();
    } else {
      ++i;
      i %= m;
      ++guard;
    }
  }
  out.push_back({ring[0], ring[1], ring[2]});
  return out;
}

/// Closes the single boundary loop by walls straight down to z = 0 and a flat bottom.
void close_by_extrusion(WorkMesh& mesh, const std::vector<int>& loop, double bed_tolerance_mm,
                        const std::string& name)
{
  const std::size_t n = loop.size();
  std::vector<int> bottom(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int v = loop[i];
    const Eigen::Vector3d p = mesh.positions[static_cast<std::size_t>(v)];
    if (p.z() <= bed_tolerance_mm) {
      bottom[i] = v;
    } else {
      bottom[i] = static_cast<int>(mesh.positions.size());
      mesh.positions.emplace_back(p.x(), p.y(), 0.0);
      mesh.original_index.push_back(-1);
    }
  }
  const bool with_uv = !mesh.corner_uv.empty();
  auto add = [&](int a, int b, int c) {
    if (a == b || b == c || a == c) {
      return;
    }
    mesh.triangles.push_back({a, b, c});
    mesh.triangle_material.push_back(-1);
    if (with_uv) {
      mesh.corner_uv.insert(mesh.corner_uv.end(), 3, Eigen::Vector2f(0.0f, 0.0f));
    }
  };
  // The loop runs u -> v along its triangles, so the wall next to that edge must run v -> u.
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = (i + 1) % n;
    const int u = loop[i];
    const int v = loop[j];
    add(v, u, bottom[i]);
    add(v, bottom[i], bottom[j]);
  }
  // The bottom runs against the loop as well.
  std::vector<int> cap(bottom.rbegin(), bottom.rend());
  std::vector<Eigen::Vector2d> outline;
  outline.reserve(n);
  for (int v : cap) {
    outline.push_back(mesh.positions[static_cast<std::size_t>(v)].head<2>());
  }
  const auto ears = ear_clip(outline);
  if (ears.empty()) {
    throw InputError(
        fmt::format("{}: cannot close the open boundary: its outline seen from above overlaps itself", name));
  }
  for (const auto& ear : ears) {
    add(cap[static_cast<std::size_t>(ear[0])], cap[static_cast<std::size_t>(ear[1])],
        cap[static_cast<std::size_t>(ear[2])]);
  }
}

double signed_volume(const WorkMesh& mesh)
{
  double volume6 = 0.0;
  for (const auto& t : mesh.triangles) {
    const auto& a = mesh.positions[static_cast<std::size_t>(t[0])];
    const auto& b = mesh.positions[static_cast<std::size_t>(t[1])];
    const auto& c = mesh.positions[static_cast<std::size_t>(t[2])];
    volume6 += a.dot(b.cross(c));
  }
  return volume6 / 6.0;
}

std::size_t count_components(const WorkMesh& mesh, std::vector<int>& component_of_vertex)
{
  UnionFind sets(mesh.positions.size());
  for (const auto& t : mesh.triangles) {
    sets.unite(t[0], t[1]);
    sets.unite(t[1], t[2]);
  }
  std::unordered_map<int, int> ids;
  component_of_vertex.assign(mesh.positions.size(), -1);
  std::vector<char> used(mesh.positions.size(), 0);
  for (const auto& t : mesh.triangles) {
    for (int v : t) {
      used[static_cast<std::size_t>(v)] = 1;
    }
  }
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    if (used[v]) {
      auto [it, inserted] = ids.try_emplace(sets.find(static_cast<int>(v)), static_cast<int>(ids.size()));
      component_of_vertex[v] = it->second;
    }
  }
  return ids.size();
}

Eigen::Matrix3d up_rotation(char up)
{
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (up == 'y') {
    // model y -> machine z, model z -> machine -y (a right-handed quarter turn about x)
    r << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  }
  return r;
}

}  // namespace

double millimetres_per_unit(const std::string& units)
{
  if (units == "mm") {
    return 1.0;
  }
  if (units == "cm") {
    return 10.0;
  }
  if (units == "m") {
    return 1000.0;
  }
  if (units == "in") {
    return 25.4;
  }
  throw InputError(fmt::format("--units: unknown unit '{}' (use mm, cm, m or in)", units));
}

namespace detail {

Mold build_mold(MeshSoup soup, const MoldLoadOptions& options, const MachineProfile& machine,
                const std::string& name)
{
  // The user's --units / --up, else the format's own convention (glTF: metres, +Y up).
  const std::string units = options.units.value_or(soup.units);
  const double unit_mm = millimetres_per_unit(units);
  const char given_up = options.up.value_or(soup.up);
  const char up = static_cast<char>(std::tolower(static_cast<unsigned char>(given_up)));
  if (up != 'z' && up != 'y') {
    throw InputError(fmt::format("--up: unknown axis '{}' (use z or y)", given_up));
  }
  if (options.fit_mm && (!std::isfinite(*options.fit_mm) || *options.fit_mm <= 0.0)) {
    throw InputError(fmt::format("--fit-mm: must be a positive size in mm, got {}", *options.fit_mm));
  }
  if (soup.triangles.empty()) {
    throw InputError(fmt::format("{}: no triangles", name));
  }
  std::vector<std::string> notes = std::move(soup.notes);
  WorkMesh mesh = weld(soup, name, notes);
  if (mesh.triangles.empty()) {
    throw InputError(fmt::format("{}: no triangles (all are degenerate)", name));
  }

  check_manifold(mesh, Topology(mesh.triangles), name);
  std::vector<int> component_of_vertex;
  const std::size_t parts = count_components(mesh, component_of_vertex);
  const std::size_t flipped = orient_consistently(mesh, name);
  const auto loops = boundary_loops(mesh);
  if (parts > 1) {
    std::vector<char> open(parts, 0);
    for (const auto& loop : loops) {
      open[static_cast<std::size_t>(component_of_vertex[static_cast<std::size_t>(loop.front())])] = 1;
    }
    const auto open_parts = static_cast<std::size_t>(std::count(open.begin(), open.end(), 1));
    throw InputError(fmt::format(
        "{}: {} separate parts ({} of them open); a mold must be one connected surface: merge the parts into "
        "one solid first",
        name, parts, open_parts));
  }
  if (loops.size() > 1) {
    throw InputError(
        fmt::format("{}: open mesh with {} boundary loops; only a mesh with one boundary loop can be closed",
                    name, loops.size()));
  }
  {
    const Topology topology(mesh.triangles);
    const auto euler = static_cast<long>(mesh.positions.size()) - static_cast<long>(topology.edges().size()) +
                       static_cast<long>(mesh.triangles.size());
    const long genus = (2 - static_cast<long>(loops.size()) - euler) / 2;
    if (genus > 0) {
      throw InputError(
          fmt::format("{}: genus {} surface ({} handle{}); the paper's method handles genus-0 molds only",
                      name, genus, genus, genus == 1 ? "" : "s"));
    }
  }

  // Placement: rotate (--up), scale (--units or --fit-mm), centre on x = y = 0, lowest point on the bed.
  Placement placement;
  placement.rotation = up_rotation(up);
  placement.units = units;
  placement.up = up;
  Eigen::Vector3d low = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d high = -low;
  for (auto& p : mesh.positions) {
    p = placement.rotation * p;
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  const Eigen::Vector3d extent = high - low;
  if (options.fit_mm) {
    const double horizontal = std::max(extent.x(), extent.y());
    if (!(horizontal > 0.0)) {
      throw InputError(fmt::format("{}: --fit-mm needs a model with a horizontal extent", name));
    }
    placement.scale = *options.fit_mm / horizontal;
  } else {
    placement.scale = unit_mm;
  }
  if (!(extent.z() * placement.scale > 0.0) || !(extent.x() > 0.0) || !(extent.y() > 0.0)) {
    throw InputError(fmt::format("{}: the model is flat (no volume)", name));
  }
  const Eigen::Vector3d centre = 0.5 * (low + high);
  placement.offset_mm = -placement.scale * Eigen::Vector3d(centre.x(), centre.y(), low.z());
  for (auto& p : mesh.positions) {
    p = placement.scale * p + placement.offset_mm;
  }
  for (auto& p : mesh.positions) {
    // The lowest point is exactly on the bed, not 1e-15 below it.
    p.z() = std::max(p.z(), 0.0);
  }

  int closing_faces_begin = -1;
  if (loops.size() == 1) {
    closing_faces_begin = static_cast<int>(mesh.triangles.size());
    const double tolerance = 1e-9 * std::max(1.0, extent.norm() * placement.scale);
    close_by_extrusion(mesh, loops.front(), tolerance, name);
    notes.push_back(fmt::format(
        "the model was open (one boundary loop of {} edges): closed by extruding the boundary straight down "
        "to "
        "the bed ({} faces added)",
        loops.front().size(), mesh.triangles.size() - static_cast<std::size_t>(closing_faces_begin)));
    orient_consistently(mesh, name);
  }
  const double volume_mm3 = signed_volume(mesh);
  const Eigen::Vector3d box_mm = placement.scale * extent;
  if (std::abs(volume_mm3) < 1e-6 * box_mm.prod()) {
    throw InputError(fmt::format(
        "{}: the surface encloses no volume{}", name,
        closing_faces_begin >= 0 ? " after closing its boundary (does the opening face up?)" : ""));
  }
  if (volume_mm3 < 0.0) {
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
      mesh.flip(f);
    }
    if (closing_faces_begin < 0) {
      notes.push_back("all faces pointed inward: flipped to point outward");
    }
  } else if (flipped > 0) {
    notes.push_back(fmt::format("{} faces were oriented against their neighbours: flipped", flipped));
  }

  const Eigen::Vector3d size_mm = placement.scale * extent;
  const std::string machine_label =
      machine.name.empty() ? std::string() : fmt::format(" of machine {}", machine.name);
  if (options.check_machine_fit &&
      (size_mm.x() > machine.working_area_x_mm || size_mm.y() > machine.working_area_y_mm)) {
    throw InputError(fmt::format(
        "{}: footprint {:.1f} x {:.1f} mm is larger than the working area {:g} x {:g} mm{} (use --units "
        "or --fit-mm)",
        name, size_mm.x(), size_mm.y(), machine.working_area_x_mm, machine.working_area_y_mm, machine_label));
  }
  if (options.check_machine_fit && size_mm.z() > machine.max_draw_depth_mm) {
    throw InputError(
        fmt::format("{}: height {:.1f} mm exceeds the maximum draw depth {:g} mm{} (use --units or --fit-mm)",
                    name, size_mm.z(), machine.max_draw_depth_mm, machine_label));
  }

  Mold mold;
  mold.vertices_mm.resize(static_cast<Eigen::Index>(mesh.positions.size()), 3);
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    mold.vertices_mm.row(static_cast<Eigen::Index>(v)) = mesh.positions[v].transpose();
  }
  mold.faces.resize(static_cast<Eigen::Index>(mesh.triangles.size()), 3);
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      mold.faces(static_cast<Eigen::Index>(f), k) = mesh.triangles[f][static_cast<std::size_t>(k)];
    }
  }
  if (!mesh.corner_uv.empty()) {
    mold.corner_uv.resize(static_cast<Eigen::Index>(mesh.corner_uv.size()), 2);
    for (std::size_t c = 0; c < mesh.corner_uv.size(); ++c) {
      mold.corner_uv.row(static_cast<Eigen::Index>(c)) = mesh.corner_uv[c].cast<double>().transpose();
    }
  }
  // The texture: the one covering most triangles; the pattern uses one image.
  std::map<std::string, std::size_t> texture_use;
  for (int material : mesh.triangle_material) {
    if (material >= 0 && static_cast<std::size_t>(material) < soup.material_textures.size() &&
        !soup.material_textures[static_cast<std::size_t>(material)].empty()) {
      ++texture_use[soup.material_textures[static_cast<std::size_t>(material)]];
    }
  }
  std::size_t best = 0;
  for (const auto& [texture, count] : texture_use) {
    if (count > best) {
      best = count;
      mold.texture_path = texture;
    }
  }
  if (const auto embedded = soup.embedded_textures.find(mold.texture_path);
      embedded != soup.embedded_textures.end()) {
    mold.texture_bytes = std::move(embedded->second);
  }
  if (texture_use.size() > 1) {
    notes.push_back(
        fmt::format("the model uses {} textures; only {} is used", texture_use.size(), mold.texture_path));
  }
  mold.placement = placement;
  mold.source_path = name;
  mold.closing_faces_begin = closing_faces_begin;
  mold.notes = std::move(notes);
  return mold;
}

}  // namespace detail

Mold place_mold(Positions3 vertices, Triangles faces, const MoldLoadOptions& options,
                const MachineProfile& machine, std::string source_name)
{
  detail::MeshSoup soup;
  soup.positions.reserve(static_cast<std::size_t>(vertices.rows()));
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    soup.positions.emplace_back(vertices.row(v).transpose());
  }
  soup.triangles.reserve(static_cast<std::size_t>(faces.rows()));
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    soup.triangles.push_back({faces(f, 0), faces(f, 1), faces(f, 2)});
  }
  return detail::build_mold(std::move(soup), options, machine, source_name);
}

void write_stl(const Mold& mold, const std::filesystem::path& path, bool to_model_coordinates)
{
  namespace fs = std::filesystem;
  const fs::path temporary = path.string() + fmt::format(".tmp-{}", ::getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw InputError(fmt::format("{}: cannot write the file", path.string()));
    }
    char header[80] = {};
    std::snprintf(header, sizeof header, "thermoform mold (%s)",
                  to_model_coordinates ? "model frame" : "machine mm");
    out.write(header, sizeof header);
    const auto count = static_cast<std::uint32_t>(mold.faces.rows());
    out.write(reinterpret_cast<const char*>(&count), sizeof count);
    for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
      std::array<Eigen::Vector3d, 3> corners;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d p = mold.vertices_mm.row(mold.faces(f, k)).transpose();
        corners[static_cast<std::size_t>(k)] = to_model_coordinates ? mold.placement.to_model(p) : p;
      }
      Eigen::Vector3d normal = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
      if (normal.norm() > 0.0) {
        normal.normalize();
      }
      std::array<float, 12> record{};
      for (int i = 0; i < 3; ++i) {
        record[static_cast<std::size_t>(i)] = static_cast<float>(normal[i]);
        for (int k = 0; k < 3; ++k) {
          record[static_cast<std::size_t>(3 + 3 * k + i)] =
              static_cast<float>(corners[static_cast<std::size_t>(k)][i]);
        }
      }
      out.write(reinterpret_cast<const char*>(record.data()), sizeof record);
      const std::uint16_t attribute = 0;
      out.write(reinterpret_cast<const char*>(&attribute), sizeof attribute);
    }
    out.flush();
    if (!out) {
      std::error_code ignored;
      fs::remove(temporary, ignored);
      throw InputError(fmt::format("{}: write error", path.string()));
    }
  }
  std::error_code ec;
  fs::rename(temporary, path, ec);
  if (ec) {
    fs::remove(temporary, ec);
    throw InputError(fmt::format("{}: cannot write the file ({})", path.string(), ec.message()));
  }
}

}  // namespace thermoform::sim
