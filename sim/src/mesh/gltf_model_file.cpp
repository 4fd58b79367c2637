// Reading a glTF 2.0 model (.gltf with its files, .glb) into a triangle soup through tinygltf: the
// triangles of every primitive of the default scene's nodes with their transforms applied, the
// material's base-colour texture and its texture coordinates. Images are kept encoded and decoded
// by the pattern stage's one decoder (pattern/texture.cpp), so a glTF texture gets the same checks
// and size limit as any other. The coordinates stay in the file's frame (metres, +Y up): the soup
// says so, and build_mold applies it unless the user's --units / --up say otherwise.

#include <fmt/format.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstring>
#include <limits>
#include <optional>

#include "thermoform/sim/errors.hpp"

#include "mesh/mesh_soup.hpp"
#include "mesh/model_file_checks.hpp"

namespace thermoform::sim::detail {
namespace {

namespace fs = std::filesystem;

/// tinygltf's image callback: keep the file's bytes as they are (no decoding here). `model` is the
/// model being loaded. tinygltf 2.7 hands over an image's buffer view without checking that the view
/// lies inside its buffer (a fuzz finding), so that is checked here before anything is read.
bool keep_encoded(tinygltf::Image* image, int index, std::string* error, std::string*, int, int,
                  const unsigned char* bytes, int size, void* model)
{
  if (image->bufferView >= 0) {
    const auto* m = static_cast<const tinygltf::Model*>(model);
    const tinygltf::BufferView& view = m->bufferViews[static_cast<std::size_t>(image->bufferView)];
    const std::size_t buffer_size = m->buffers[static_cast<std::size_t>(view.buffer)].data.size();
    if (view.byteOffset > buffer_size || view.byteLength > buffer_size - view.byteOffset || size < 0) {
      *error += fmt::format(
          "image {} lies outside its buffer (buffer view {}: {} bytes from offset {} in a "
          "buffer of {})\n",
          index, image->bufferView, view.byteLength, view.byteOffset, buffer_size);
      return false;
    }
  }
  image->image.assign(bytes, bytes + std::max(size, 0));
  image->as_is = true;
  return true;
}

std::string first_line(const std::string& text)
{
  std::string line = text.substr(0, text.find('\n'));
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) {
    line.pop_back();
  }
  return line;
}

/// Reads accessors with their bounds checked; every problem is an InputError naming the file.
class AccessorReader {
 public:
  AccessorReader(const tinygltf::Model& model, std::string name) : model_(model), name_(std::move(name)) {}

  /// Element `i` of accessor `index` as up to 4 doubles (normalised integers scaled to [0, 1]).
  /// `what` names the use in errors ("POSITION of mesh 0 primitive 1").
  class View {
   public:
    [[nodiscard]] std::size_t count() const { return count_; }
    [[nodiscard]] double component(std::size_t i, int c) const
    {
      const unsigned char* p = data_ + i * stride_ + static_cast<std::size_t>(c) * component_size_;
      switch (component_type_) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
          float f = 0;
          std::memcpy(&f, p, sizeof f);
          return f;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          return normalized_ ? *p / 255.0 : *p;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          std::uint16_t v = 0;
          std::memcpy(&v, p, sizeof v);
          return normalized_ ? v / 65535.0 : v;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          std::uint32_t v = 0;
          std::memcpy(&v, p, sizeof v);
          return v;
        }
        default:
          return 0.0;
      }
    }

   private:
    friend class AccessorReader;
    const unsigned char* data_ = nullptr;
    std::size_t count_ = 0;
    std::size_t stride_ = 0;
    std::size_t component_size_ = 0;
    int component_type_ = 0;
    bool normalized_ = false;
  };

  /// The accessor `index`, which must have `components` components of one of `component_types`.
  [[nodiscard]] View view(int index, int components, std::initializer_list<int> component_types,
                          const std::string& what) const
  {
    if (index < 0 || static_cast<std::size_t>(index) >= model_.accessors.size()) {
      fail(what, fmt::format("refers to accessor {}, but the file has {}", index, model_.accessors.size()));
    }
    const tinygltf::Accessor& accessor = model_.accessors[static_cast<std::size_t>(index)];
    const std::string where = fmt::format("{} (accessor {})", what, index);
    if (accessor.sparse.isSparse) {
      fail(where, "is sparse, which is not supported");
    }
    if (tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(accessor.type)) != components) {
      fail(where, fmt::format("has {} components per element, expected {}",
                              tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(accessor.type)),
                              components));
    }
    if (std::find(component_types.begin(), component_types.end(), accessor.componentType) ==
        component_types.end()) {
      fail(where, fmt::format("has component type {}, which is not allowed here", accessor.componentType));
    }
    if (accessor.bufferView < 0 ||
        static_cast<std::size_t>(accessor.bufferView) >= model_.bufferViews.size()) {
      fail(where, fmt::format("refers to buffer view {}, but the file has {}", accessor.bufferView,
                              model_.bufferViews.size()));
    }
    const tinygltf::BufferView& buffer_view =
        model_.bufferViews[static_cast<std::size_t>(accessor.bufferView)];
    if (buffer_view.buffer < 0 || static_cast<std::size_t>(buffer_view.buffer) >= model_.buffers.size()) {
      fail(where, fmt::format("buffer view {} refers to buffer {}, but the file has {}", accessor.bufferView,
                              buffer_view.buffer, model_.buffers.size()));
    }
    const auto& buffer = model_.buffers[static_cast<std::size_t>(buffer_view.buffer)].data;
    View v;
    v.component_type_ = accessor.componentType;
    v.normalized_ = accessor.normalized;
    v.component_size_ = static_cast<std::size_t>(
        tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(accessor.componentType)));
    const std::size_t element_size = v.component_size_ * static_cast<std::size_t>(components);
    v.stride_ = buffer_view.byteStride != 0 ? buffer_view.byteStride : element_size;
    v.count_ = accessor.count;
    // Overflow-safe: each term is bounded by the buffer size before it is added.
    const std::size_t view_end = buffer_view.byteOffset + buffer_view.byteLength;
    const bool view_fits = buffer_view.byteOffset <= buffer.size() &&
                           buffer_view.byteLength <= buffer.size() && view_end <= buffer.size();
    const std::size_t start = buffer_view.byteOffset + accessor.byteOffset;
    const bool fits = view_fits && accessor.byteOffset <= buffer_view.byteLength &&
                      v.stride_ >= element_size &&
                      (v.count_ == 0 || (v.count_ - 1 <= (view_end - start) / v.stride_ &&
                                         start + (v.count_ - 1) * v.stride_ + element_size <= view_end));
    if (!fits) {
      fail(where, fmt::format("{} elements do not fit in buffer view {} ({} bytes from offset {})", v.count_,
                              accessor.bufferView, buffer_view.byteLength, buffer_view.byteOffset));
    }
    v.data_ = buffer.data() + start;
    return v;
  }

  [[noreturn]] void fail(const std::string& what, const std::string& problem) const
  {
    throw InputError(fmt::format("{}: {} {}", name_, what, problem));
  }

 private:
  const tinygltf::Model& model_;
  std::string name_;
};

Eigen::Matrix4d node_matrix(const tinygltf::Node& node)
{
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (node.matrix.size() == 16) {
    for (int k = 0; k < 16; ++k) {
      m(k % 4, k / 4) = node.matrix[static_cast<std::size_t>(k)];  // column-major
    }
    return m;
  }
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  if (node.translation.size() == 3) {
    t.translate(Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]));
  }
  if (node.rotation.size() == 4) {  // x, y, z, w
    t.rotate(Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2])
                 .normalized());
  }
  if (node.scale.size() == 3) {
    t.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
  }
  return t.matrix();
}

class SoupBuilder {
 public:
  SoupBuilder(const tinygltf::Model& model, const fs::path& path, MeshSoup& soup)
      : model_(model), name_(path.string()), dir_(path.parent_path()), accessors_(model, name_), soup_(soup)
  {
    soup_.material_textures.assign(model_.materials.size(), std::string());
  }

  void add_scene_or_all_meshes()
  {
    if (!model_.scenes.empty()) {
      const int scene =
          model_.defaultScene >= 0 && static_cast<std::size_t>(model_.defaultScene) < model_.scenes.size()
              ? model_.defaultScene
              : 0;
      std::vector<char> on_path(model_.nodes.size(), 0);
      for (int node : model_.scenes[static_cast<std::size_t>(scene)].nodes) {
        add_node(node, Eigen::Matrix4d::Identity(), on_path);
      }
    } else {
      // No scene: the meshes as they are (the spec lets a file be a library of meshes).
      for (std::size_t m = 0; m < model_.meshes.size(); ++m) {
        add_mesh(static_cast<int>(m), Eigen::Matrix4d::Identity());
      }
    }
    if (any_uv_) {
      // Primitives without texture coordinates get zeros, as OBJ faces without vt do.
      soup_.corner_uv.reserve(corner_uv_.size());
      for (const auto& uv : corner_uv_) {
        soup_.corner_uv.push_back(uv.value_or(Eigen::Vector2f::Zero()));
      }
    }
  }

 private:
  void add_node(int index, const Eigen::Matrix4d& parent, std::vector<char>& on_path)
  {
    if (index < 0 || static_cast<std::size_t>(index) >= model_.nodes.size()) {
      accessors_.fail("scene",
                      fmt::format("refers to node {}, but the file has {}", index, model_.nodes.size()));
    }
    auto& visiting = on_path[static_cast<std::size_t>(index)];
    if (visiting != 0) {
      accessors_.fail(fmt::format("node {}", index), "is its own ancestor (a cycle in the node tree)");
    }
    visiting = 1;
    const tinygltf::Node& node = model_.nodes[static_cast<std::size_t>(index)];
    const Eigen::Matrix4d transform = parent * node_matrix(node);
    if (node.mesh >= 0) {
      add_mesh(node.mesh, transform);
    }
    for (int child : node.children) {
      add_node(child, transform, on_path);
    }
    visiting = 0;
  }

  void add_mesh(int index, const Eigen::Matrix4d& transform)
  {
    if (static_cast<std::size_t>(index) >= model_.meshes.size()) {
      accessors_.fail("a node",
                      fmt::format("refers to mesh {}, but the file has {}", index, model_.meshes.size()));
    }
    const tinygltf::Mesh& mesh = model_.meshes[static_cast<std::size_t>(index)];
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      add_primitive(mesh.primitives[p], fmt::format("mesh {} primitive {}", index, p), transform);
    }
  }

  void add_primitive(const tinygltf::Primitive& primitive, const std::string& what,
                     const Eigen::Matrix4d& transform)
  {
    if (primitive.mode != TINYGLTF_MODE_TRIANGLES && primitive.mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
        primitive.mode != TINYGLTF_MODE_TRIANGLE_FAN) {
      accessors_.fail(what, fmt::format("has mode {} ({}); only triangles make a surface", primitive.mode,
                                        mode_name(primitive.mode)));
    }
    const auto position = primitive.attributes.find("POSITION");
    if (position == primitive.attributes.end()) {
      accessors_.fail(what, "has no POSITION attribute");
    }
    const auto points = accessors_.view(position->second, 3, {TINYGLTF_COMPONENT_TYPE_FLOAT},
                                        fmt::format("POSITION of {}", what));
    const auto base = static_cast<int>(soup_.positions.size());
    for (std::size_t i = 0; i < points.count(); ++i) {
      const Eigen::Vector4d p(points.component(i, 0), points.component(i, 1), points.component(i, 2), 1.0);
      soup_.positions.push_back((transform * p).head<3>());
    }

    const int material = primitive.material;
    if (material >= 0 && static_cast<std::size_t>(material) >= model_.materials.size()) {
      accessors_.fail(
          what, fmt::format("refers to material {}, but the file has {}", material, model_.materials.size()));
    }
    int texcoord_set = -1;
    if (material >= 0) {
      texcoord_set = material_texture(material);
    }
    std::optional<AccessorReader::View> uvs;
    if (texcoord_set >= 0) {
      const std::string attribute = fmt::format("TEXCOORD_{}", texcoord_set);
      const auto texcoord = primitive.attributes.find(attribute);
      if (texcoord == primitive.attributes.end()) {
        accessors_.fail(what, fmt::format("has a base-colour texture but no {} attribute", attribute));
      }
      uvs = accessors_.view(texcoord->second, 2,
                            {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                             TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
                            fmt::format("{} of {}", attribute, what));
      if (uvs->count() != points.count()) {
        accessors_.fail(
            what, fmt::format("has {} texture coordinates for {} positions", uvs->count(), points.count()));
      }
      any_uv_ = true;
    }

    std::vector<std::size_t> corners;
    if (primitive.indices >= 0) {
      const auto indices =
          accessors_.view(primitive.indices, 1,
                          {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                           TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
                          fmt::format("indices of {}", what));
      corners.reserve(indices.count());
      for (std::size_t i = 0; i < indices.count(); ++i) {
        const auto v = static_cast<std::size_t>(indices.component(i, 0));
        if (v >= points.count()) {
          accessors_.fail(fmt::format("indices of {}", what),
                          fmt::format("refer to vertex {}, but the primitive has {}", v, points.count()));
        }
        corners.push_back(v);
      }
    } else {
      for (std::size_t i = 0; i < points.count(); ++i) {
        corners.push_back(i);
      }
    }
    for (const auto& t : triangles(corners, primitive.mode)) {
      soup_.triangles.push_back(
          {base + static_cast<int>(t[0]), base + static_cast<int>(t[1]), base + static_cast<int>(t[2])});
      soup_.triangle_material.push_back(material);
      for (std::size_t k : t) {
        if (uvs) {
          // glTF's UV origin is the image's top-left corner; Texture's (OBJ's) is the bottom-left.
          corner_uv_.emplace_back(Eigen::Vector2f(static_cast<float>(uvs->component(k, 0)),
                                                  1.0f - static_cast<float>(uvs->component(k, 1))));
        } else {
          corner_uv_.emplace_back(std::nullopt);
        }
      }
    }
  }

  static std::vector<std::array<std::size_t, 3>> triangles(const std::vector<std::size_t>& c, int mode)
  {
    std::vector<std::array<std::size_t, 3>> out;
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      for (std::size_t i = 0; i + 2 < c.size(); i += 3) {
        out.push_back({c[i], c[i + 1], c[i + 2]});
      }
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      for (std::size_t i = 0; i + 2 < c.size(); ++i) {
        // Every other triangle of a strip is reversed to keep one winding.
        out.push_back(i % 2 == 0 ? std::array{c[i], c[i + 1], c[i + 2]}
                                 : std::array{c[i + 1], c[i], c[i + 2]});
      }
    } else {
      for (std::size_t i = 1; i + 1 < c.size(); ++i) {
        out.push_back({c[0], c[i], c[i + 1]});
      }
    }
    return out;
  }

  static const char* mode_name(int mode)
  {
    switch (mode) {
      case TINYGLTF_MODE_POINTS:
        return "points";
      case TINYGLTF_MODE_LINE:
        return "lines";
      case TINYGLTF_MODE_LINE_LOOP:
        return "line loop";
      case TINYGLTF_MODE_LINE_STRIP:
        return "line strip";
      default:
        return "unknown";
    }
  }

  /// Registers material `m`'s base-colour image under the name the soup uses for it; returns the
  /// TEXCOORD set it samples, or -1 without a texture.
  int material_texture(int m)
  {
    const tinygltf::Material& material = model_.materials[static_cast<std::size_t>(m)];
    const tinygltf::TextureInfo& info = material.pbrMetallicRoughness.baseColorTexture;
    if (info.index < 0) {
      return -1;
    }
    const std::string what = fmt::format("material {} ('{}')", m, material.name);
    if (static_cast<std::size_t>(info.index) >= model_.textures.size()) {
      accessors_.fail(
          what, fmt::format("refers to texture {}, but the file has {}", info.index, model_.textures.size()));
    }
    const int source = model_.textures[static_cast<std::size_t>(info.index)].source;
    if (source < 0 || static_cast<std::size_t>(source) >= model_.images.size()) {
      accessors_.fail(what, fmt::format("texture {} refers to image {}, but the file has {}", info.index,
                                        source, model_.images.size()));
    }
    const tinygltf::Image& image = model_.images[static_cast<std::size_t>(source)];
    const bool external = !image.uri.empty() && !tinygltf::IsDataURI(image.uri);
    // An external image is named by its file, so messages and model_texture_paths() show it.
    const std::string texture_name =
        external ? (dir_ / image.uri).lexically_normal().string() : fmt::format("{}#image{}", name_, source);
    if (image.image.empty()) {
      accessors_.fail(what, external ? fmt::format("texture image {} not found (looked in {})", image.uri,
                                                   dir_.empty() ? std::string(".") : dir_.string())
                                     : fmt::format("texture image {} is empty", source));
    }
    soup_.material_textures[static_cast<std::size_t>(m)] = texture_name;
    soup_.embedded_textures.try_emplace(texture_name, image.image);
    return info.texCoord;
  }

  const tinygltf::Model& model_;
  std::string name_;
  fs::path dir_;
  AccessorReader accessors_;
  MeshSoup& soup_;
  std::vector<std::optional<Eigen::Vector2f>> corner_uv_;  ///< per triangle corner, unset without UVs
  bool any_uv_ = false;
};

}  // namespace

MeshSoup read_gltf_file(const fs::path& path, bool binary)
{
  // Read once: checked as the other formats are, then parsed by tinygltf from memory (external
  // buffers and images relative to the file's directory, as tinygltf's file readers do).
  const std::string bytes = read_model_bytes(path);
  check_model_file(bytes, binary ? "glb" : "gltf", path.string());
  if (bytes.size() > std::numeric_limits<unsigned int>::max()) {
    throw InputError(fmt::format("{}: {} bytes, more than tinygltf reads", path.string(), bytes.size()));
  }
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&keep_encoded, &model);
  std::string error;
  std::string warning;
  const std::string base_dir = path.parent_path().string();
  const auto length = static_cast<unsigned int>(bytes.size());
  bool ok = false;
  try {
    ok = binary ? loader.LoadBinaryFromMemory(&model, &error, &warning,
                                              reinterpret_cast<const unsigned char*>(bytes.data()), length,
                                              base_dir)
                : loader.LoadASCIIFromString(&model, &error, &warning, bytes.data(), length, base_dir);
  } catch (const std::exception& e) {
    // A library that throws on input it should refuse: still the user's file that is wrong.
    throw InputError(fmt::format("{}: cannot read the file as glTF 2.0 (tinygltf failed on it: {})",
                                 path.string(), first_line(e.what())));
  }
  if (!ok) {
    throw InputError(fmt::format("{}: cannot read the file as glTF 2.0 ({})", path.string(),
                                 error.empty() ? std::string("no reason given") : first_line(error)));
  }
  MeshSoup soup;
  soup.units.assign(1, 'm');  // glTF 2.0: metres, +Y up (spec section 3.4)
  soup.up = 'y';
  SoupBuilder builder(model, path, soup);
  builder.add_scene_or_all_meshes();
  return soup;
}

}  // namespace thermoform::sim::detail
