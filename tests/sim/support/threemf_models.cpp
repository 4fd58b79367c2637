#include "support/threemf_models.hpp"

#include <Model/COM/NMR_DLLInterfaces.h>

#include <Eigen/Geometry>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "support/gltf_models.hpp"

namespace thermoform::sim::testing {
namespace {

struct Released {
  NMR::PLib3MFBase* instance = nullptr;
  ~Released()
  {
    if (instance != nullptr) {
      NMR::lib3mf_release(instance);
    }
  }
};

void check(LIB3MFRESULT result, const char* step)
{
  if (result != LIB3MF_OK) {
    throw std::runtime_error(std::string("lib3mf: ") + step + " failed");
  }
}

DWORD unit_of(const std::string& unit)
{
  if (unit == "cm") {
    return NMR::MODELUNIT_CENTIMETER;
  }
  if (unit == "m") {
    return NMR::MODELUNIT_METER;
  }
  if (unit == "in") {
    return NMR::MODELUNIT_INCH;
  }
  return NMR::MODELUNIT_MILLIMETER;
}

}  // namespace

void write_textured_3mf(const std::filesystem::path& path, const Positions3& vertices, const Triangles& faces,
                        const char* unit, const Eigen::Vector3d& build_offset, bool texture)
{
  NMR::PLib3MFModel* model = nullptr;
  check(NMR::lib3mf_createmodel(&model), "createmodel");
  const Released model_scope{model};
  check(NMR::lib3mf_model_setunit(model, unit_of(unit)), "setunit");
  NMR::PLib3MFModelMeshObject* mesh = nullptr;
  check(NMR::lib3mf_model_addmeshobject(model, &mesh), "addmeshobject");
  const Released mesh_scope{mesh};
  std::vector<NMR::MODELMESHVERTEX> v(static_cast<std::size_t>(vertices.rows()));
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    for (int d = 0; d < 3; ++d) {
      v[static_cast<std::size_t>(i)].m_fPosition[d] = static_cast<float>(vertices(i, d));
    }
  }
  std::vector<NMR::MODELMESHTRIANGLE> t(static_cast<std::size_t>(faces.rows()));
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      t[static_cast<std::size_t>(f)].m_nIndices[k] = static_cast<DWORD>(faces(f, k));
    }
  }
  check(NMR::lib3mf_meshobject_setgeometry(mesh, v.data(), static_cast<DWORD>(v.size()), t.data(),
                                           static_cast<DWORD>(t.size())),
        "setgeometry");
  if (texture) {
    std::vector<unsigned char> png = red_over_blue_png();
    NMR::PLib3MFModelAttachment* attachment = nullptr;
    std::string uri = "/3D/Textures/colours.png";
    std::string relation = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dtexture";
    check(NMR::lib3mf_model_addattachmentutf8(model, uri.data(), relation.data(), &attachment),
          "addattachment");
    const Released attachment_scope{attachment};
    check(NMR::lib3mf_attachment_readfrombuffer(attachment, png.data(), png.size()), "readfrombuffer");
    NMR::PLib3MFModelTexture2D* image = nullptr;
    check(NMR::lib3mf_model_addtexture2dfromattachment(model, attachment, &image), "addtexture2d");
    const Released image_scope{image};
    check(NMR::lib3mf_texture2d_setcontenttype(image, NMR::MODELTEXTURETYPE_PNG), "setcontenttype");
    DWORD id = 0;
    check(NMR::lib3mf_resource_getresourceid(image, &id), "getresourceid");
    std::vector<NMR::MODELMESHTEXTURE2D> uv(t.size());
    for (Eigen::Index f = 0; f < faces.rows(); ++f) {
      const Eigen::Vector3d a = vertices.row(faces(f, 0));
      const Eigen::Vector3d b = vertices.row(faces(f, 1));
      const Eigen::Vector3d c = vertices.row(faces(f, 2));
      const bool up = (b - a).cross(c - a).normalized().z() > 0.5;
      auto& corner = uv[static_cast<std::size_t>(f)];
      corner.m_nTextureID = id;
      for (int k = 0; k < 3; ++k) {
        corner.m_fU[k] = 0.5f;
        corner.m_fV[k] = 1.0f - (up ? kRedV : kBlueV);  // 3MF's v points up the image
      }
    }
    NMR::PLib3MFPropertyHandler* handler = nullptr;
    check(NMR::lib3mf_meshobject_createpropertyhandler(mesh, &handler), "createpropertyhandler");
    const Released handler_scope{handler};
    check(NMR::lib3mf_propertyhandler_settexturearray(handler, uv.data()), "settexturearray");
    // lib3mf writes triangle properties only with an object-level default.
    NMR::PLib3MFDefaultPropertyHandler* defaults = nullptr;
    check(NMR::lib3mf_object_createdefaultpropertyhandler(mesh, &defaults), "createdefaultpropertyhandler");
    const Released defaults_scope{defaults};
    check(NMR::lib3mf_defaultpropertyhandler_settexture(defaults, id, 0.5f, 1.0f - kBlueV), "settexture");
  }
  NMR::MODELTRANSFORM shift{};
  for (int r = 0; r < 3; ++r) {
    shift.m_fFields[r][r] = 1.0f;
    shift.m_fFields[r][3] = static_cast<float>(build_offset[r]);
  }
  NMR::PLib3MFModelBuildItem* item = nullptr;
  check(NMR::lib3mf_model_addbuilditem(model, mesh, &shift, &item), "addbuilditem");
  const Released item_scope{item};
  NMR::PLib3MFModelWriter* writer = nullptr;
  check(NMR::lib3mf_model_querywriter(model, "3mf", &writer), "querywriter");
  const Released writer_scope{writer};
  if (NMR::lib3mf_writer_writetofileutf8(writer, path.string().c_str()) != LIB3MF_OK) {
    DWORD code = 0;
    LPCSTR message = nullptr;
    NMR::lib3mf_getlasterror(writer, &code, &message);
    throw std::runtime_error("lib3mf: cannot write " + path.string() + ": " +
                             (message != nullptr ? message : "?"));
  }
}

}  // namespace thermoform::sim::testing
