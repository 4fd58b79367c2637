#include "support/gltf_models.hpp"

#include <Eigen/Geometry>
#include <fstream>
#include <stdexcept>

#include "gltf/formed_gltf.hpp"
#include "mesh/mold_shapes.hpp"

namespace thermoform::sim::testing {

std::vector<unsigned char> red_over_blue_png()
{
  return encode_png(RgbImage{1, 2, {255, 0, 0, 0, 0, 255}});
}

namespace {

int add_view(tinygltf::Model& model, const void* data, std::size_t bytes)
{
  auto& buffer = model.buffers[0].data;
  while (buffer.size() % 4 != 0) {
    buffer.push_back(0);
  }
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.size();
  view.byteLength = bytes;
  const auto* p = static_cast<const unsigned char*>(data);
  buffer.insert(buffer.end(), p, p + bytes);
  model.bufferViews.push_back(view);
  return static_cast<int>(model.bufferViews.size()) - 1;
}

int add_accessor(tinygltf::Model& model, int view, int type, std::size_t count)
{
  tinygltf::Accessor accessor;
  accessor.bufferView = view;
  accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.type = type;
  accessor.count = count;
  model.accessors.push_back(accessor);
  return static_cast<int>(model.accessors.size()) - 1;
}

}  // namespace

tinygltf::Model textured_gltf(const Positions3& vertices_m, const Triangles& faces,
                              const Eigen::Vector3d& node_scale)
{
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.buffers.emplace_back();
  std::vector<float> positions;
  std::vector<float> uvs;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices_m.row(faces(f, 0));
    const Eigen::Vector3d b = vertices_m.row(faces(f, 1));
    const Eigen::Vector3d c = vertices_m.row(faces(f, 2));
    const bool up = (b - a).cross(c - a).normalized().y() > 0.5;
    for (int k = 0; k < 3; ++k) {
      for (int d = 0; d < 3; ++d) {
        positions.push_back(static_cast<float>(vertices_m(faces(f, k), d)));
      }
      uvs.push_back(0.5f);
      uvs.push_back(up ? kRedV : kBlueV);
    }
  }
  const std::size_t corners = positions.size() / 3;
  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] =
      add_accessor(model, add_view(model, positions.data(), positions.size() * sizeof(float)),
                   TINYGLTF_TYPE_VEC3, corners);
  primitive.attributes["TEXCOORD_0"] = add_accessor(
      model, add_view(model, uvs.data(), uvs.size() * sizeof(float)), TINYGLTF_TYPE_VEC2, corners);
  primitive.material = 0;
  const std::vector<unsigned char> png = red_over_blue_png();
  tinygltf::Image image;
  image.mimeType = "image/png";
  image.bufferView = add_view(model, png.data(), png.size());
  model.images.push_back(image);
  tinygltf::Texture texture;
  texture.source = 0;
  model.textures.push_back(texture);
  tinygltf::Material material;
  material.name = "red top";
  material.pbrMetallicRoughness.baseColorTexture.index = 0;
  material.pbrMetallicRoughness.baseColorTexture.texCoord = 0;
  model.materials.push_back(material);
  tinygltf::Mesh mesh;
  mesh.primitives.push_back(primitive);
  model.meshes.push_back(mesh);
  // A parent that moves and a child that scales: the reader must compose both.
  tinygltf::Node parent;
  parent.translation = {3.0, 0.5, -2.0};
  parent.children = {1};
  tinygltf::Node child;
  child.mesh = 0;
  child.scale = {node_scale.x(), node_scale.y(), node_scale.z()};
  model.nodes = {parent, child};
  tinygltf::Scene scene;
  scene.nodes = {0};
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  return model;
}

void gltf_box(double sx, double sy, double sz, Positions3& vertices_m, Triangles& faces)
{
  vertices_m.resize(8, 3);
  for (int i = 0; i < 8; ++i) {
    vertices_m.row(i) << ((i & 1) ? 0.5 : -0.5) * sx, (i & 2) ? sy : 0.0, ((i & 4) ? 0.5 : -0.5) * sz;
  }
  // Outward, counter-clockwise: -y, +y, -z, +z, -x, +x.
  faces.resize(12, 3);
  faces << 0, 1, 5, 0, 5, 4, 2, 6, 7, 2, 7, 3, 0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 4, 6, 0, 6, 2, 1, 3, 7,
      1, 7, 5;
}

Positions3 machine_mm_to_gltf(const Positions3& vertices_mm)
{
  Positions3 out(vertices_mm.rows(), 3);
  for (Eigen::Index v = 0; v < vertices_mm.rows(); ++v) {
    out.row(v) << vertices_mm(v, 0) / 1000.0, vertices_mm(v, 2) / 1000.0, -vertices_mm(v, 1) / 1000.0;
  }
  return out;
}

std::filesystem::path write_textured_obj(const std::filesystem::path& dir, const std::string& name,
                                         const Positions3& vertices_mm, const Triangles& faces)
{
  const auto png = red_over_blue_png();
  std::ofstream(dir / (name + ".png"), std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  std::ofstream(dir / (name + ".mtl")) << "newmtl red_top\nmap_Kd " << name << ".png\n";
  std::ofstream obj(dir / (name + ".obj"));
  obj << "mtllib " << name << ".mtl\nvt 0.5 " << 1.0f - kRedV << "\nvt 0.5 " << 1.0f - kBlueV
      << "\nusemtl red_top\n";
  obj.precision(17);
  for (Eigen::Index v = 0; v < vertices_mm.rows(); ++v) {
    obj << "v " << vertices_mm(v, 0) << " " << vertices_mm(v, 1) << " " << vertices_mm(v, 2) << "\n";
  }
  for (Eigen::Index t = 0; t < faces.rows(); ++t) {
    const Eigen::Vector3d a = vertices_mm.row(faces(t, 0));
    const Eigen::Vector3d b = vertices_mm.row(faces(t, 1));
    const Eigen::Vector3d c = vertices_mm.row(faces(t, 2));
    const int uv = (b - a).cross(c - a).normalized().z() > 0.5 ? 1 : 2;
    obj << "f";
    for (int k = 0; k < 3; ++k) {
      obj << " " << faces(t, k) + 1 << "/" << uv;
    }
    obj << "\n";
  }
  return dir / (name + ".obj");
}

void write_gltf(const tinygltf::Model& model, const std::filesystem::path& path, bool binary)
{
  tinygltf::TinyGLTF writer;
  // Keep images as they are: a uri stays a uri, a buffer view stays one.
  writer.SetImageWriter([](const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*,
                           void*) { return false; },
                        nullptr);
  tinygltf::Model copy = model;
  if (!writer.WriteGltfSceneToFile(&copy, path.string(), false, true, true, binary)) {
    throw std::runtime_error("cannot write " + path.string());
  }
}

Mold small_machine_cone()
{
  MachineProfile machine;
  machine.working_area_x_mm = 40.0;
  machine.working_area_y_mm = 40.0;
  return make_truncated_cone(8.0, 4.0, 7.0, 48, machine);
}

std::filesystem::path write_textured_glb(const Mold& mold, const std::filesystem::path& path)
{
  write_gltf(textured_gltf(machine_mm_to_gltf(mold.vertices_mm), mold.faces), path, true);
  return path;
}

}  // namespace thermoform::sim::testing
