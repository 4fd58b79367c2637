// Reading model files into a triangle soup. STL, PLY and OFF go through OpenMesh's
// readers with our own importer, so that non-manifold input reaches our validation instead
// of being dropped face by face inside OpenMesh. Their structure is checked before
// (model_file_checks) and what the reader delivered after, because OpenMesh skips what it
// cannot parse. OBJ is parsed here: OpenMesh's OBJ reader
// cannot resolve Windows-style map_Kd paths and we need per-corner UVs with materials.

#include <fmt/format.h>

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/Options.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <system_error>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/geometry.hpp"

#include "mesh/mesh_soup.hpp"
#include "mesh/model_file_checks.hpp"
#include "mesh/mold_loader.hpp"

namespace thermoform::sim {
namespace detail {
namespace {

namespace fs = std::filesystem;
using OpenMesh::FaceHandle;
using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;

std::string lower(std::string text)
{
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

/// Collects what OpenMesh's readers find, without building a half-edge structure.
class SoupImporter final : public OpenMesh::IO::BaseImporter {
 public:
  explicit SoupImporter(MeshSoup& soup) : soup_(soup) {}

  VertexHandle add_vertex(const OpenMesh::Vec3f& p) override
  {
    return add_vertex(OpenMesh::Vec3d(p[0], p[1], p[2]));
  }
  VertexHandle add_vertex(const OpenMesh::Vec3d& p) override
  {
    soup_.positions.emplace_back(p[0], p[1], p[2]);
    vertex_uv_.emplace_back(0.0f, 0.0f);
    return VertexHandle(static_cast<int>(soup_.positions.size()) - 1);
  }
  VertexHandle add_vertex() override { return add_vertex(OpenMesh::Vec3d(0, 0, 0)); }
  HalfedgeHandle add_edge(VertexHandle, VertexHandle) override { return HalfedgeHandle(); }

  FaceHandle add_face(const VHandles& indices) override
  {
    polygons_.emplace_back();
    for (const auto& vh : indices) {
      polygons_.back().push_back(vh.idx());
    }
    polygon_uv_.emplace_back();
    return FaceHandle(static_cast<int>(polygons_.size()) - 1);
  }
  FaceHandle add_face(HalfedgeHandle) override { return FaceHandle(); }

  void add_face_texcoords(FaceHandle fh, VertexHandle, const std::vector<OpenMesh::Vec2f>& uv) override
  {
    if (fh.is_valid() && static_cast<std::size_t>(fh.idx()) < polygon_uv_.size()) {
      auto& out = polygon_uv_[static_cast<std::size_t>(fh.idx())];
      for (const auto& t : uv) {
        out.emplace_back(t[0], t[1]);
      }
    }
  }
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<OpenMesh::Vec3f>&) override {}
  void set_face_texindex(FaceHandle, int) override {}
  void set_point(VertexHandle vh, const OpenMesh::Vec3f& p) override
  {
    if (vh.is_valid() && static_cast<std::size_t>(vh.idx()) < soup_.positions.size()) {
      soup_.positions[static_cast<std::size_t>(vh.idx())] = Eigen::Vector3d(p[0], p[1], p[2]);
    }
  }
  void set_halfedge(VertexHandle, HalfedgeHandle) override {}
  void set_normal(VertexHandle, const OpenMesh::Vec3f&) override {}
  void set_normal(VertexHandle, const OpenMesh::Vec3d&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec3f&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec4f&) override {}
  void set_texcoord(VertexHandle vh, const OpenMesh::Vec2f& uv) override
  {
    if (vh.is_valid() && static_cast<std::size_t>(vh.idx()) < vertex_uv_.size()) {
      vertex_uv_[static_cast<std::size_t>(vh.idx())] = Eigen::Vector2f(uv[0], uv[1]);
      has_vertex_uv_ = true;
    }
  }
  void set_status(VertexHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_next(HalfedgeHandle, HalfedgeHandle) override {}
  void set_face(HalfedgeHandle, FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HalfedgeHandle, const OpenMesh::Vec2f&) override {}
  void set_texcoord(VertexHandle, const OpenMesh::Vec3f&) override {}
  void set_texcoord(HalfedgeHandle, const OpenMesh::Vec3f&) override {}
  void set_status(HalfedgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec3f&) override {}
  void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec4f&) override {}
  void set_status(OpenMesh::EdgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_normal(FaceHandle, const OpenMesh::Vec3f&) override {}
  void set_normal(FaceHandle, const OpenMesh::Vec3d&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec3f&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec4f&) override {}
  void set_status(FaceHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}
  size_t n_vertices() const override { return soup_.positions.size(); }
  size_t n_faces() const override { return polygons_.size(); }
  size_t n_edges() const override { return 0; }

  /// Throws InputError naming `name` when the reader delivered other counts than the header declared,
  /// or a face refers to a vertex that was not read.
  void check_delivered(const DeclaredCounts& declared, const std::string& name) const
  {
    if (declared.vertices && *declared.vertices != soup_.positions.size()) {
      throw InputError(fmt::format("{}: the header declares {} vertices but {} could be read", name,
                                   *declared.vertices, soup_.positions.size()));
    }
    if (declared.faces && *declared.faces != polygons_.size()) {
      throw InputError(fmt::format("{}: the header declares {} faces but {} could be read", name,
                                   *declared.faces, polygons_.size()));
    }
    for (std::size_t f = 0; f < polygons_.size(); ++f) {
      for (int v : polygons_[f]) {
        if (v < 0 || static_cast<std::size_t>(v) >= soup_.positions.size()) {
          throw InputError(fmt::format("{}: face {} refers to vertex {}, but the file has {} vertices", name,
                                       f, v, soup_.positions.size()));
        }
      }
    }
  }

  /// Fan-triangulates the polygons into the soup, with per-corner UVs when the file had them.
  void finish_soup()
  {
    bool any_face_uv = false;
    for (std::size_t f = 0; f < polygons_.size(); ++f) {
      any_face_uv = any_face_uv || polygon_uv_[f].size() == polygons_[f].size();
    }
    const bool with_uv = has_vertex_uv_ || any_face_uv;
    for (std::size_t f = 0; f < polygons_.size(); ++f) {
      const auto& poly = polygons_[f];
      const bool face_uv = polygon_uv_[f].size() == poly.size();
      auto corner_uv = [&](std::size_t k) {
        if (face_uv) {
          return polygon_uv_[f][k];
        }
        const int v = poly[k];
        return v >= 0 && static_cast<std::size_t>(v) < vertex_uv_.size()
                   ? vertex_uv_[static_cast<std::size_t>(v)]
                   : Eigen::Vector2f(0.0f, 0.0f);
      };
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
        soup_.triangles.push_back({poly[0], poly[k], poly[k + 1]});
        soup_.triangle_material.push_back(-1);
        if (with_uv) {
          soup_.corner_uv.push_back(corner_uv(0));
          soup_.corner_uv.push_back(corner_uv(k));
          soup_.corner_uv.push_back(corner_uv(k + 1));
        }
      }
    }
  }

 private:
  MeshSoup& soup_;
  std::vector<std::vector<int>> polygons_;
  std::vector<std::vector<Eigen::Vector2f>> polygon_uv_;
  std::vector<Eigen::Vector2f> vertex_uv_;
  bool has_vertex_uv_ = false;
};

MeshSoup read_with_openmesh(const fs::path& path, const std::string& format)
{
  std::string bytes = read_model_bytes(path);
  const DeclaredCounts declared = check_model_file(bytes, format, path.string());
  bytes = {};
  MeshSoup soup;
  SoupImporter importer(soup);
  OpenMesh::IO::Options options = OpenMesh::IO::Options::VertexTexCoord | OpenMesh::IO::Options::FaceTexCoord;
  // OpenMesh reports parse problems on its own streams; we only need the verdict.
  const bool ok = OpenMesh::IO::IOManager().read(path.string(), importer, options);
  if (!ok) {
    throw InputError(fmt::format("{}: cannot parse the file as {}", path.string(), format));
  }
  importer.check_delivered(declared, path.string());
  importer.finish_soup();
  return soup;
}

/// A path written in a .mtl, possibly Windows style (".\tex.jpg", "textures\a.png"), made absolute
/// against the .mtl's directory; falls back to a case-insensitive match of the file name.
std::string resolve_texture(const fs::path& mtl_dir, std::string written)
{
  std::replace(written.begin(), written.end(), '\\', '/');
  while (written.rfind("./", 0) == 0) {
    written.erase(0, 2);
  }
  std::error_code ec;
  fs::path candidate = fs::path(written).is_absolute() ? fs::path(written) : mtl_dir / written;
  if (fs::is_regular_file(candidate, ec)) {
    return fs::absolute(candidate, ec).lexically_normal().string();
  }
  const std::string wanted = lower(fs::path(written).filename().string());
  for (const auto& entry : fs::directory_iterator(mtl_dir, ec)) {
    if (lower(entry.path().filename().string()) == wanted && entry.is_regular_file(ec)) {
      return fs::absolute(entry.path(), ec).lexically_normal().string();
    }
  }
  return {};
}

/// Texture per material name from a .mtl file (materials without map_Kd map to "").
std::map<std::string, std::string> read_mtl(const fs::path& mtl_path, std::vector<std::string>& notes)
{
  std::map<std::string, std::string> textures;
  std::ifstream in(mtl_path);
  if (!in) {
    notes.push_back(fmt::format("material library {} not found; no texture", mtl_path.string()));
    return textures;
  }
  std::string line;
  std::string current;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') {
      line.pop_back();
    }
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "newmtl") {
      words >> std::ws;
      std::getline(words, current);
      textures[current];
    } else if (keyword == "map_Kd" && !current.empty()) {
      // Options like "-s 1 1 1" may precede the file name: the name is the last word.
      std::string word;
      std::string last;
      while (words >> word) {
        last = word;
      }
      const std::string resolved = resolve_texture(mtl_path.parent_path(), last);
      if (resolved.empty()) {
        notes.push_back(fmt::format("texture {} of material {} not found", last, current));
      }
      textures[current] = resolved;
    }
  }
  return textures;
}

/// One OBJ index ("3", "-1", "3/4/5", "3//5") resolved to 0-based, or -1 for none.
int obj_index(const std::string& text, std::size_t count)
{
  if (text.empty()) {
    return -1;
  }
  long value = 0;
  try {
    value = std::stol(text);
  } catch (const std::exception&) {
    return -2;
  }
  if (value > 0) {
    return value <= static_cast<long>(count) ? static_cast<int>(value - 1) : -2;
  }
  if (value < 0) {
    return -value <= static_cast<long>(count) ? static_cast<int>(static_cast<long>(count) + value) : -2;
  }
  return -2;
}

MeshSoup read_obj(const fs::path& path)
{
  std::ifstream in(path);
  if (!in) {
    throw InputError(fmt::format("{}: cannot open the file", path.string()));
  }
  MeshSoup soup;
  std::vector<Eigen::Vector2f> uvs;
  std::map<std::string, std::string> mtl_textures;
  std::map<std::string, int> material_index;
  int current_material = -1;
  bool any_uv = false;
  std::vector<std::array<int, 3>> corner_uv_index;  // per triangle, -1 when a corner has no vt
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') {
      line.pop_back();
    }
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "v") {
      Eigen::Vector3d p;
      std::string x, y, z;
      words >> x >> y >> z;
      try {
        p = Eigen::Vector3d(std::stod(x), std::stod(y), std::stod(z));
      } catch (const std::exception&) {
        throw InputError(fmt::format("{}: line {}: bad vertex '{}'", path.string(), line_number, line));
      }
      soup.positions.push_back(p);
    } else if (keyword == "vt") {
      std::string u, v;
      words >> u >> v;
      try {
        uvs.emplace_back(std::stof(u), v.empty() ? 0.0f : std::stof(v));
      } catch (const std::exception&) {
        throw InputError(
            fmt::format("{}: line {}: bad texture coordinate '{}'", path.string(), line_number, line));
      }
    } else if (keyword == "f") {
      std::vector<int> vertex;
      std::vector<int> uv;
      std::string corner;
      while (words >> corner) {
        const std::size_t slash = corner.find('/');
        const std::string v_text = corner.substr(0, slash);
        std::string t_text;
        if (slash != std::string::npos) {
          const std::size_t slash2 = corner.find('/', slash + 1);
          t_text =
              corner.substr(slash + 1, slash2 == std::string::npos ? std::string::npos : slash2 - slash - 1);
        }
        const int vi = obj_index(v_text, soup.positions.size());
        const int ti = obj_index(t_text, uvs.size());
        if (vi < 0 || ti == -2) {
          throw InputError(fmt::format("{}: line {}: face refers to a missing vertex or texture coordinate",
                                       path.string(), line_number));
        }
        vertex.push_back(vi);
        uv.push_back(ti);
      }
      if (vertex.size() < 3) {
        throw InputError(
            fmt::format("{}: line {}: face with fewer than 3 corners", path.string(), line_number));
      }
      for (std::size_t k = 1; k + 1 < vertex.size(); ++k) {
        soup.triangles.push_back({vertex[0], vertex[k], vertex[k + 1]});
        corner_uv_index.push_back({uv[0], uv[k], uv[k + 1]});
        soup.triangle_material.push_back(current_material);
        any_uv = any_uv || uv[0] >= 0 || uv[k] >= 0 || uv[k + 1] >= 0;
      }
    } else if (keyword == "mtllib") {
      words >> std::ws;
      std::string name;
      std::getline(words, name);
      std::replace(name.begin(), name.end(), '\\', '/');
      for (const auto& [material, texture] : read_mtl(path.parent_path() / name, soup.notes)) {
        mtl_textures[material] = texture;
      }
    } else if (keyword == "usemtl") {
      words >> std::ws;
      std::string name;
      std::getline(words, name);
      auto [it, inserted] = material_index.try_emplace(name, static_cast<int>(soup.material_textures.size()));
      if (inserted) {
        const auto found = mtl_textures.find(name);
        soup.material_textures.push_back(found == mtl_textures.end() ? std::string() : found->second);
      }
      current_material = it->second;
    }
  }
  if (in.bad()) {
    throw InputError(fmt::format("{}: read error", path.string()));
  }
  if (any_uv) {
    soup.corner_uv.reserve(3 * corner_uv_index.size());
    for (const auto& corners : corner_uv_index) {
      for (int t : corners) {
        soup.corner_uv.push_back(t >= 0 ? uvs[static_cast<std::size_t>(t)] : Eigen::Vector2f(0.0f, 0.0f));
      }
    }
  }
  return soup;
}

}  // namespace

std::string read_model_bytes(const fs::path& path)
{
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in) {
    throw InputError(fmt::format("{}: cannot read the file", path.string()));
  }
  return std::move(text).str();
}

MeshSoup read_mesh_file(const std::string& path_text)
{
  const fs::path path(path_text);
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    throw InputError(fmt::format("{}: no such file", path_text));
  }
  if (!fs::is_regular_file(path, ec)) {
    throw InputError(fmt::format("{}: not a regular file", path_text));
  }
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe || probe.peek() == std::ifstream::traits_type::eof()) {
      throw InputError(
          fmt::format("{}: {}", path_text, probe ? "the file is empty" : "cannot read the file"));
    }
  }
  const std::string extension = lower(path.extension().string());
  if (extension == ".obj") {
    return read_obj(path);
  }
  if (extension == ".stl" || extension == ".ply" || extension == ".off") {
    return read_with_openmesh(path, extension.substr(1));
  }
  if (extension == ".glb" || extension == ".gltf") {
    return read_gltf_file(path, extension == ".glb");
  }
  if (extension == ".3mf") {
    return read_3mf_file(path);
  }
  throw InputError(
      fmt::format("{}: unknown model format '{}' (use .stl, .obj, .ply, .off, .gltf, .glb or .3mf)",
                  path_text, path.extension().string()));
}

}  // namespace detail

MoldLoadOptions mold_load_options(const PlanOptions& options)
{
  MoldLoadOptions load;
  load.units = options.units;
  load.fit_mm = options.fit_mm;
  if (options.up && !options.up->empty()) {
    load.up = options.up->front();
  }
  return load;
}

Mold load_mold(const std::filesystem::path& path, const MoldLoadOptions& options,
               const MachineProfile& machine)
{
  return detail::build_mold(detail::read_mesh_file(path.string()), options, machine, path.string());
}

std::vector<std::string> model_texture_paths(const std::filesystem::path& path)
{
  const detail::MeshSoup soup = detail::read_mesh_file(path.string());
  std::vector<std::string> textures;
  for (const auto& texture : soup.material_textures) {
    const bool is_file = !texture.empty() && (!soup.embedded_textures.contains(texture) ||
                                              std::filesystem::is_regular_file(texture));
    if (is_file && std::find(textures.begin(), textures.end(), texture) == textures.end()) {
      textures.push_back(texture);
    }
  }
  return textures;
}

}  // namespace thermoform::sim
