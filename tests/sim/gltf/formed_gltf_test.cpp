#include "gltf/formed_gltf.hpp"

#include <tiny_gltf.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

std::uint32_t u32(const std::string& bytes, std::size_t at)
{
  std::uint32_t v = 0;
  std::memcpy(&v, bytes.data() + at, 4);
  return v;
}

TEST(FormedGlb, IsAValidBinaryGltfWithTheSheetAndTheModel)
{
  FormedSheet f;
  f.sheet = testing::grid_sheet(20.0, 6);
  const auto n = f.sheet.rest_mm.rows();
  f.positions_mm.resize(n, 3);
  for (Eigen::Index v = 0; v < n; ++v) {
    f.positions_mm.row(v) << f.sheet.rest_mm(v, 0), f.sheet.rest_mm(v, 1), 2.0;
  }
  const Mold mold = testing::box_mold(-5, 5, -5, 5, 2);
  RgbImage image;
  image.width = 4;
  image.height = 2;
  image.rgb.assign(4 * 2 * 3, 200);
  const fs::path path = fs::path(THERMOFORM_BINARY_DIR) / "formed_gltf_test.glb";
  write_formed_glb(path.string(), f, image, Eigen::Vector2d(-10, -10), Eigen::Vector2d(10, 10), mold);

  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GE(bytes.size(), 28u);
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  EXPECT_EQ(u32(bytes, 4), 2u) << "container version 2";
  EXPECT_EQ(u32(bytes, 8), bytes.size()) << "header length is the file's";
  const std::uint32_t json_length = u32(bytes, 12);
  EXPECT_EQ(u32(bytes, 16), 0x4E4F534Au) << "first chunk is JSON";
  const nlohmann::json j = nlohmann::json::parse(bytes.substr(20, json_length));
  const std::size_t bin_at = 20 + json_length;
  ASSERT_LE(bin_at + 8, bytes.size());
  EXPECT_EQ(u32(bytes, bin_at + 4), 0x004E4942u) << "second chunk is BIN";
  const std::uint32_t bin_length = u32(bytes, bin_at);
  EXPECT_EQ(j["asset"]["version"], "2.0");
  ASSERT_EQ(j["meshes"].size(), 2u);
  EXPECT_EQ(j["meshes"][0]["name"], "formed sheet");
  EXPECT_EQ(j["meshes"][1]["name"], "model");
  ASSERT_EQ(j["buffers"].size(), 1u);
  EXPECT_EQ(j["buffers"][0]["byteLength"].get<std::uint32_t>(), bin_length);

  // Every accessor lies inside its buffer view, every view inside the buffer.
  for (const auto& a : j["accessors"]) {
    const auto& view = j["bufferViews"][a["bufferView"].get<int>()];
    const int components = a["type"] == "SCALAR" ? 1 : a["type"] == "VEC2" ? 2 : 3;
    EXPECT_LE(a.value("byteOffset", 0) + a["count"].get<std::size_t>() * components * 4,
              view["byteLength"].get<std::size_t>());
  }
  for (const auto& view : j["bufferViews"]) {
    EXPECT_LE(view.value("byteOffset", 0u) + view["byteLength"].get<std::size_t>(), bin_length);
  }
  const auto& sheet = j["meshes"][0]["primitives"][0];
  EXPECT_EQ(j["accessors"][sheet["attributes"]["POSITION"].get<int>()]["count"].get<Eigen::Index>(), n)
      << "one glTF vertex per formed sheet vertex";
  EXPECT_EQ(j["accessors"][sheet["attributes"]["TEXCOORD_0"].get<int>()]["count"].get<Eigen::Index>(), n);
  EXPECT_EQ(j["accessors"][sheet["indices"].get<int>()]["count"].get<Eigen::Index>(),
            3 * f.sheet.triangles.rows());
  // +Y up in metres: the formed sheet at z = 2 mm is at glTF y = 0.002.
  const auto& position = j["accessors"][sheet["attributes"]["POSITION"].get<int>()];
  EXPECT_NEAR(position["max"][1].get<double>(), 0.002, 1e-7);
  EXPECT_NEAR(position["max"][0].get<double>(), 0.010, 1e-7);

  // The texture is embedded: a PNG in a buffer view, used by the sheet's material.
  ASSERT_EQ(j["images"].size(), 1u);
  EXPECT_EQ(j["images"][0]["mimeType"], "image/png");
  EXPECT_FALSE(j["images"][0].contains("uri"));
  const auto& image_view = j["bufferViews"][j["images"][0]["bufferView"].get<int>()];
  EXPECT_EQ(bytes.substr(bin_at + 8 + image_view.value("byteOffset", 0u), 4), "\x89PNG");
  EXPECT_EQ(j["materials"][sheet["material"].get<int>()]["pbrMetallicRoughness"]["baseColorTexture"]["index"],
            0);
}

TEST(FormedGlb, TinyGltfReadsItBackWithTheTextureDecoded)
{
  FormedSheet f;
  f.sheet = testing::grid_sheet(20.0, 4);
  f.positions_mm.resize(f.sheet.rest_mm.rows(), 3);
  f.positions_mm.leftCols<2>() = f.sheet.rest_mm;
  f.positions_mm.col(2).setConstant(1.0);
  RgbImage image;
  image.width = 8;
  image.height = 4;
  image.rgb.assign(8 * 4 * 3, 0);
  image.rgb[0] = 255;  // the top-left texel red
  const fs::path path = fs::path(THERMOFORM_BINARY_DIR) / "formed_gltf_read_test.glb";
  write_formed_glb(path.string(), f, image, Eigen::Vector2d(-10, -10), Eigen::Vector2d(10, 10),
                   testing::box_mold(-5, 5, -5, 5, 2));
  tinygltf::Model model;
  tinygltf::TinyGLTF reader;
  std::string error, warning;
  ASSERT_TRUE(reader.LoadBinaryFromFile(&model, &error, &warning, path.string())) << error;
  EXPECT_TRUE(error.empty()) << error;
  ASSERT_EQ(model.images.size(), 1u);
  EXPECT_EQ(model.images[0].width, 8);
  EXPECT_EQ(model.images[0].height, 4);
  ASSERT_GE(model.images[0].image.size(), 3u);
  EXPECT_EQ(model.images[0].image[0], 255);  // row 0 is the image's top, as written
  EXPECT_EQ(model.images[0].image[1], 0);
  ASSERT_EQ(model.meshes.size(), 2u);
  EXPECT_EQ(model.accessors[static_cast<std::size_t>(model.meshes[0].primitives[0].attributes.at("POSITION"))]
                .count,
            static_cast<std::size_t>(f.sheet.rest_mm.rows()));
}

TEST(FormedGlb, RestUvRunsRightAndDownFromTheTopLeft)
{
  const Eigen::Vector2d low(-10, -20), high(30, 20);
  EXPECT_TRUE(rest_uv(Eigen::Vector2d(-10, 20), low, high).isApprox(Eigen::Vector2d(0, 0)));
  EXPECT_TRUE(rest_uv(Eigen::Vector2d(30, -20), low, high).isApprox(Eigen::Vector2d(1, 1)));
  EXPECT_TRUE(rest_uv(Eigen::Vector2d(10, 10), low, high).isApprox(Eigen::Vector2d(0.5, 0.25)));
}

}  // namespace
}  // namespace thermoform::sim
