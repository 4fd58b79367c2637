// Reading a 3MF model into a triangle soup through lib3mf 1.8 (lib3mf-dev, which also writes the kit's
// kit.3mf): the mesh objects of every build item, with the item's and the components' transforms, in the
// model's unit (the <model unit="..."> attribute, millimetres by default) and +Z up, as 3MF defines.
// Per-triangle texture coordinates of the materials extension (<texture2dgroup>) become corner UVs; the
// texture's image is kept encoded (the pattern stage decodes it) under "<file>#<path in the package>".
// 3MF's UV origin is the image's bottom-left corner, as Texture's.

#include <Model/COM/NMR_DLLInterfaces.h>
#include <fmt/format.h>

#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>

#include "thermoform/sim/errors.hpp"

#include "mesh/mesh_soup.hpp"

namespace thermoform::sim::detail {
namespace {

namespace fs = std::filesystem;

/// Releases a lib3mf instance at the end of its scope.
struct Released {
  NMR::PLib3MFBase* instance = nullptr;
  Released() = default;
  explicit Released(NMR::PLib3MFBase* base) : instance(base) {}
  Released(const Released&) = delete;
  Released& operator=(const Released&) = delete;
  ~Released()
  {
    if (instance != nullptr) {
      NMR::lib3mf_release(instance);
    }
  }
};

using Affine = Eigen::Matrix<double, 3, 4>;

Affine affine(const NMR::MODELTRANSFORM& t)
{
  Affine m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      m(r, c) = t.m_fFields[r][c];
    }
  }
  return m;
}

Affine compose(const Affine& outer, const Affine& inner)
{
  Affine m;
  m.leftCols<3>() = outer.leftCols<3>() * inner.leftCols<3>();
  m.col(3) = outer.leftCols<3>() * inner.col(3) + outer.col(3);
  return m;
}

const char* unit_name(DWORD unit)
{
  switch (unit) {
    case NMR::MODELUNIT_MILLIMETER:
      return "mm";
    case NMR::MODELUNIT_CENTIMETER:
      return "cm";
    case NMR::MODELUNIT_METER:
      return "m";
    case NMR::MODELUNIT_INCH:
      return "in";
    default:
      return nullptr;  // micron and foot: --units has no name for them
  }
}

class ThreeMfReader {
 public:
  explicit ThreeMfReader(const fs::path& path) : name_(path.string()) {}

  MeshSoup read()
  {
    NMR::PLib3MFModel* model = nullptr;
    check(NMR::lib3mf_createmodel(&model), nullptr, "createmodel");
    model_.instance = model;
    NMR::PLib3MFModelReader* reader = nullptr;
    check(NMR::lib3mf_model_queryreader(model, "3mf", &reader), model, "queryreader");
    const Released reader_scope(reader);
    if (NMR::lib3mf_reader_readfromfileutf8(reader, name_.c_str()) != LIB3MF_OK) {
      throw InputError(fmt::format("{}: cannot read the file as 3MF ({})", name_, last_error(reader)));
    }
    DWORD unit = NMR::MODELUNIT_MILLIMETER;
    check(NMR::lib3mf_model_getunit(model, &unit), model, "getunit");
    const char* units = unit_name(unit);
    if (units == nullptr) {
      throw InputError(
          fmt::format("{}: the model's unit is {}, which --units cannot say; save it in mm, cm, m "
                      "or inch",
                      name_, unit == NMR::MODELUNIT_MICROMETER ? "micron" : "foot"));
    }
    soup_.units = units;
    soup_.up = 'z';

    NMR::PLib3MFModelBuildItemIterator* items = nullptr;
    check(NMR::lib3mf_model_getbuilditems(model, &items), model, "getbuilditems");
    const Released items_scope(items);
    BOOL has_next = 0;
    while (NMR::lib3mf_builditemiterator_movenext(items, &has_next) == LIB3MF_OK && has_next) {
      NMR::PLib3MFModelBuildItem* item = nullptr;
      check(NMR::lib3mf_builditemiterator_getcurrent(items, &item), items, "getcurrent");
      const Released item_scope(item);
      Affine transform = Affine::Identity();
      BOOL has_transform = 0;
      check(NMR::lib3mf_builditem_hasobjecttransform(item, &has_transform), item, "hasobjecttransform");
      if (has_transform) {
        NMR::MODELTRANSFORM t{};
        check(NMR::lib3mf_builditem_getobjecttransform(item, &t), item, "getobjecttransform");
        transform = affine(t);
      }
      NMR::PLib3MFModelObjectResource* object = nullptr;
      check(NMR::lib3mf_builditem_getobjectresource(item, &object), item, "getobjectresource");
      const Released object_scope(object);
      add_object(object, transform, 0);
    }
    if (any_uv_) {
      soup_.corner_uv.reserve(corner_uv_.size());
      for (const auto& uv : corner_uv_) {
        soup_.corner_uv.push_back(uv);
      }
    }
    return std::move(soup_);
  }

 private:
  static std::string last_error(NMR::PLib3MFBase* instance)
  {
    DWORD code = 0;
    LPCSTR message = nullptr;
    if (instance != nullptr && NMR::lib3mf_getlasterror(instance, &code, &message) == LIB3MF_OK &&
        message != nullptr && *message != '\0') {
      return message;
    }
    return fmt::format("lib3mf error {:#x}", static_cast<unsigned>(code));
  }

  void check(LIB3MFRESULT result, NMR::PLib3MFBase* instance, const char* step) const
  {
    if (result != LIB3MF_OK) {
      throw InputError(
          fmt::format("{}: cannot read the 3MF ({} failed: {})", name_, step, last_error(instance)));
    }
  }

  void add_object(NMR::PLib3MFModelObjectResource* object, const Affine& transform, int depth)
  {
    if (depth > 32) {
      throw InputError(fmt::format("{}: components nest deeper than 32 levels", name_));
    }
    BOOL is_mesh = 0;
    check(NMR::lib3mf_object_ismeshobject(object, &is_mesh), object, "ismeshobject");
    if (is_mesh) {
      add_mesh(object, transform);
      return;
    }
    BOOL is_components = 0;
    check(NMR::lib3mf_object_iscomponentsobject(object, &is_components), object, "iscomponentsobject");
    if (!is_components) {
      return;
    }
    DWORD count = 0;
    check(NMR::lib3mf_componentsobject_getcomponentcount(object, &count), object, "getcomponentcount");
    for (DWORD c = 0; c < count; ++c) {
      NMR::PLib3MFModelComponent* component = nullptr;
      check(NMR::lib3mf_componentsobject_getcomponent(object, c, &component), object, "getcomponent");
      const Released component_scope(component);
      NMR::MODELTRANSFORM t{};
      check(NMR::lib3mf_component_gettransform(component, &t), component, "gettransform");
      NMR::PLib3MFModelObjectResource* inner = nullptr;
      check(NMR::lib3mf_component_getobjectresource(component, &inner), component, "getobjectresource");
      const Released inner_scope(inner);
      add_object(inner, compose(transform, affine(t)), depth + 1);
    }
  }

  void add_mesh(NMR::PLib3MFModelMeshObject* mesh, const Affine& transform)
  {
    DWORD vertex_count = 0;
    DWORD triangle_count = 0;
    check(NMR::lib3mf_meshobject_getvertexcount(mesh, &vertex_count), mesh, "getvertexcount");
    check(NMR::lib3mf_meshobject_gettrianglecount(mesh, &triangle_count), mesh, "gettrianglecount");
    std::vector<NMR::MODELMESHVERTEX> vertices(vertex_count);
    std::vector<NMR::MODELMESHTRIANGLE> triangles(triangle_count);
    if (vertex_count > 0) {
      check(NMR::lib3mf_meshobject_getvertices(mesh, vertices.data(), vertex_count, nullptr), mesh,
            "getvertices");
    }
    if (triangle_count > 0) {
      check(NMR::lib3mf_meshobject_gettriangleindices(mesh, triangles.data(), triangle_count, nullptr), mesh,
            "gettriangleindices");
    }
    const auto base = static_cast<int>(soup_.positions.size());
    for (const auto& v : vertices) {
      const Eigen::Vector4d p(v.m_fPosition[0], v.m_fPosition[1], v.m_fPosition[2], 1.0);
      soup_.positions.push_back(transform * p);
    }
    std::vector<NMR::MODELMESHTEXTURE2D> textures(triangle_count);
    if (triangle_count > 0) {
      NMR::PLib3MFPropertyHandler* handler = nullptr;
      check(NMR::lib3mf_meshobject_createpropertyhandler(mesh, &handler), mesh, "createpropertyhandler");
      const Released handler_scope(handler);
      // Triangles with another kind of property (or none) come back with texture id 0.
      if (NMR::lib3mf_propertyhandler_gettexturearray(handler, textures.data()) != LIB3MF_OK) {
        textures.assign(triangle_count, NMR::MODELMESHTEXTURE2D{});
      }
    }
    for (DWORD t = 0; t < triangle_count; ++t) {
      const auto& tri = triangles[t];
      for (DWORD index : tri.m_nIndices) {
        if (index >= vertex_count) {
          throw InputError(fmt::format("{}: triangle {} refers to vertex {}, but the object has {}", name_, t,
                                       index, vertex_count));
        }
      }
      soup_.triangles.push_back({base + static_cast<int>(tri.m_nIndices[0]),
                                 base + static_cast<int>(tri.m_nIndices[1]),
                                 base + static_cast<int>(tri.m_nIndices[2])});
      const NMR::MODELMESHTEXTURE2D& texture = textures[t];
      soup_.triangle_material.push_back(texture.m_nTextureID != 0 ? material_of(texture.m_nTextureID) : -1);
      for (int k = 0; k < 3; ++k) {
        corner_uv_.emplace_back(texture.m_fU[k], texture.m_fV[k]);
      }
      any_uv_ = any_uv_ || texture.m_nTextureID != 0;
    }
  }

  /// The soup's material for the texture resource `id`, its image read from the package once.
  int material_of(DWORD id)
  {
    if (const auto found = material_.find(id); found != material_.end()) {
      return found->second;
    }
    auto* model = static_cast<NMR::PLib3MFModel*>(model_.instance);
    NMR::PLib3MFModelTexture2D* texture = nullptr;
    if (NMR::lib3mf_model_gettexture2dbyid(model, id, &texture) != LIB3MF_OK) {
      throw InputError(
          fmt::format("{}: a triangle refers to texture {}, which the file does not define", name_, id));
    }
    const Released texture_scope(texture);
    ULONG needed = 0;
    check(NMR::lib3mf_texture2d_getpathutf8(texture, nullptr, 0, &needed), texture, "getpath");
    std::string package_path(needed + 1, '\0');
    check(NMR::lib3mf_texture2d_getpathutf8(texture, package_path.data(), needed + 1, &needed), texture,
          "getpath");
    package_path.resize(needed);
    NMR::PLib3MFModelAttachment* attachment = nullptr;
    if (NMR::lib3mf_texture2d_getattachment(texture, &attachment) != LIB3MF_OK || attachment == nullptr) {
      throw InputError(fmt::format("{}: texture image {} is missing from the package", name_, package_path));
    }
    const Released attachment_scope(attachment);
    ULONG64 size = 0;
    check(NMR::lib3mf_attachment_getstreamsize(attachment, &size), attachment, "getstreamsize");
    if (size == 0) {
      throw InputError(fmt::format("{}: texture image {} is empty", name_, package_path));
    }
    std::vector<std::uint8_t> bytes(size);
    check(NMR::lib3mf_attachment_writetobuffer(attachment, bytes.data(), size), attachment, "writetobuffer");
    const std::string texture_name = fmt::format("{}#{}", name_, package_path);
    soup_.embedded_textures.try_emplace(texture_name, std::move(bytes));
    soup_.material_textures.push_back(texture_name);
    const int material = static_cast<int>(soup_.material_textures.size()) - 1;
    material_.emplace(id, material);
    return material;
  }

  std::string name_;
  Released model_;
  MeshSoup soup_;
  std::vector<Eigen::Vector2f> corner_uv_;
  bool any_uv_ = false;
  std::map<DWORD, int> material_;
};

}  // namespace

MeshSoup read_3mf_file(const fs::path& path)
{
  return ThreeMfReader(path).read();
}

}  // namespace thermoform::sim::detail
