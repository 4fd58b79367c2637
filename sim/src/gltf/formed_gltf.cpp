#include "gltf/formed_gltf.hpp"

#include <cairo.h>
#include <fmt/format.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "output/output_file.hpp"

namespace thermoform::sim {

std::vector<unsigned char> encode_png(const RgbImage& image)
{
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, image.width, image.height);
  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  for (int y = 0; y < image.height; ++y) {
    auto* out = reinterpret_cast<std::uint32_t*>(data + static_cast<std::ptrdiff_t>(y) * stride);
    const std::uint8_t* in = image.rgb.data() + static_cast<std::size_t>(y) * image.width * 3;
    for (int x = 0; x < image.width; ++x) {
      out[x] = (static_cast<std::uint32_t>(in[3 * x]) << 16) |
               (static_cast<std::uint32_t>(in[3 * x + 1]) << 8) | in[3 * x + 2];
    }
  }
  cairo_surface_mark_dirty(surface);
  std::vector<unsigned char> png;
  const cairo_status_t status = cairo_surface_write_to_png_stream(
      surface,
      [](void* closure, const unsigned char* bytes, unsigned int length) {
        auto* out = static_cast<std::vector<unsigned char>*>(closure);
        out->insert(out->end(), bytes, bytes + length);
        return CAIRO_STATUS_SUCCESS;
      },
      &png);
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error(
        fmt::format("formed.glb: cannot encode the sheet's texture ({})", cairo_status_to_string(status)));
  }
  return png;
}

namespace {

/// Appends `bytes` to the one buffer (4-byte aligned) as a new buffer view; returns its index.
int add_view(tinygltf::Model& model, const void* bytes, std::size_t size, int target)
{
  std::vector<unsigned char>& data = model.buffers[0].data;
  data.resize((data.size() + 3) & ~std::size_t{3}, 0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = size;
  view.target = target;
  const auto* b = static_cast<const unsigned char*>(bytes);
  data.insert(data.end(), b, b + size);
  model.bufferViews.push_back(view);
  return static_cast<int>(model.bufferViews.size()) - 1;
}

int add_accessor(tinygltf::Model& model, int view, int component, int type, std::size_t count,
                 const std::vector<double>& min = {}, const std::vector<double>& max = {})
{
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = component;
  a.type = type;
  a.count = count;
  a.minValues = min;
  a.maxValues = max;
  model.accessors.push_back(a);
  return static_cast<int>(model.accessors.size()) - 1;
}

/// A triangle mesh as one primitive: positions (glTF frame), optional UVs, indices; returns the mesh index.
int add_mesh(tinygltf::Model& model, const std::string& name, const Positions3& vertices_mm,
             const Triangles& triangles, const std::vector<float>& uv, int material)
{
  std::vector<float> positions;
  positions.reserve(static_cast<std::size_t>(vertices_mm.rows()) * 3);
  std::vector<double> low(3, 1e300), high(3, -1e300);
  for (Eigen::Index v = 0; v < vertices_mm.rows(); ++v) {
    const double p[3] = {vertices_mm(v, 0) / 1000.0, vertices_mm(v, 2) / 1000.0, -vertices_mm(v, 1) / 1000.0};
    for (int k = 0; k < 3; ++k) {
      positions.push_back(static_cast<float>(p[k]));
      low[k] = std::min(low[k], static_cast<double>(static_cast<float>(p[k])));
      high[k] = std::max(high[k], static_cast<double>(static_cast<float>(p[k])));
    }
  }
  std::vector<std::uint32_t> indices(triangles.data(), triangles.data() + triangles.size());
  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.material = material;
  primitive.attributes["POSITION"] = add_accessor(
      model,
      add_view(model, positions.data(), positions.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, static_cast<std::size_t>(vertices_mm.rows()), low,
      high);
  if (!uv.empty()) {
    primitive.attributes["TEXCOORD_0"] = add_accessor(
        model, add_view(model, uv.data(), uv.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER),
        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, uv.size() / 2);
  }
  primitive.indices =
      add_accessor(model,
                   add_view(model, indices.data(), indices.size() * sizeof(std::uint32_t),
                            TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                   TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
  tinygltf::Mesh mesh;
  mesh.name = name;
  mesh.primitives.push_back(primitive);
  model.meshes.push_back(mesh);
  tinygltf::Node node;
  node.name = name;
  node.mesh = static_cast<int>(model.meshes.size()) - 1;
  model.nodes.push_back(node);
  model.scenes[0].nodes.push_back(static_cast<int>(model.nodes.size()) - 1);
  return node.mesh;
}

}  // namespace

Eigen::Vector2d rest_uv(const Eigen::Vector2d& rest_mm, const Eigen::Vector2d& rest_low_mm,
                        const Eigen::Vector2d& rest_high_mm)
{
  const Eigen::Vector2d size = (rest_high_mm - rest_low_mm).cwiseMax(1e-9);
  return {(rest_mm.x() - rest_low_mm.x()) / size.x(), (rest_high_mm.y() - rest_mm.y()) / size.y()};
}

void write_formed_glb(const std::string& path, const FormedSheet& formed, const RgbImage& sheet_image,
                      const Eigen::Vector2d& rest_low_mm, const Eigen::Vector2d& rest_high_mm,
                      const Mold& mold)
{
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "thermoform-sim";
  model.buffers.resize(1);
  model.scenes.resize(1);
  model.defaultScene = 0;

  const std::vector<unsigned char> png = encode_png(sheet_image);
  tinygltf::Image image;
  image.name = "formed sheet colour";
  image.mimeType = "image/png";
  image.bufferView = add_view(model, png.data(), png.size(), 0);
  model.images.push_back(image);
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  model.samplers.push_back(sampler);
  tinygltf::Texture texture;
  texture.source = 0;
  texture.sampler = 0;
  model.textures.push_back(texture);

  tinygltf::Material sheet_material;
  sheet_material.name = "printed sheet";
  sheet_material.pbrMetallicRoughness.baseColorTexture.index = 0;
  sheet_material.pbrMetallicRoughness.metallicFactor = 0.0;
  sheet_material.pbrMetallicRoughness.roughnessFactor = 0.6;
  sheet_material.doubleSided = true;
  tinygltf::Material model_material;
  model_material.name = "model";
  model_material.pbrMetallicRoughness.baseColorFactor = {0.6, 0.6, 0.6, 1.0};
  model_material.pbrMetallicRoughness.metallicFactor = 0.0;
  model.materials = {sheet_material, model_material};

  std::vector<float> uv;
  uv.reserve(static_cast<std::size_t>(formed.sheet.rest_mm.rows()) * 2);
  for (Eigen::Index v = 0; v < formed.sheet.rest_mm.rows(); ++v) {
    const Eigen::Vector2d t = rest_uv(formed.sheet.rest_mm.row(v).transpose(), rest_low_mm, rest_high_mm);
    uv.push_back(static_cast<float>(t.x()));
    uv.push_back(static_cast<float>(t.y()));
  }
  add_mesh(model, "formed sheet", formed.positions_mm, formed.sheet.triangles, uv, 0);
  add_mesh(model, "model", mold.vertices_mm, mold.faces, {}, 1);

  detail::PendingFile pending(path);
  {
    std::ofstream out(pending.temp_path(), std::ios::binary);
    tinygltf::TinyGLTF writer;
    if (!out || !writer.WriteGltfSceneToStream(&model, out, false, true) || !out.flush()) {
      throw std::runtime_error(fmt::format("{}: cannot write glTF", path));
    }
  }
  pending.commit();
}

}  // namespace thermoform::sim
