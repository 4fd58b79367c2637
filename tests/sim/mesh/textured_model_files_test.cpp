// glTF 2.0 and 3MF models through load_mold: geometry in the format's frame (glTF: metres, +Y up; 3MF:
// its unit attribute, +Z up) placed in machine mm with z up, node and build-item transforms, the texture
// and its UVs (embedded and external), the --units / --up overrides, the formed.glb writer's model read
// back, and each bad file's one-line error.

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "gltf/formed_gltf.hpp"
#include "mesh/mesh_soup.hpp"
#include "mesh/mold_loader.hpp"
#include "pattern/pattern.hpp"
#include "support/gltf_models.hpp"
#include "support/mold_test_meshes.hpp"
#include "support/pattern_support.hpp"
#include "support/threemf_models.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;
using test_meshes::TempDir;

/// A 30 x 40 x 20 mm box (x, up, depth) written as .glb: the mesh is 20 mm tall and its node
/// doubles the height.
fs::path write_box_glb(const TempDir& dir, const std::string& name = "box.glb")
{
  Positions3 v;
  Triangles f;
  testing::gltf_box(0.03, 0.02, 0.02, v, f);
  const fs::path path = dir.path() / name;
  testing::write_gltf(testing::textured_gltf(v, f, Eigen::Vector3d(1, 2, 1)), path, true);
  return path;
}

Eigen::Vector3d extent_mm(const Mold& mold)
{
  return (mold.vertices_mm.colwise().maxCoeff() - mold.vertices_mm.colwise().minCoeff()).transpose();
}

/// The texture's colour at the centroid UV of every face whose normal points up (z > 0.9) and of every
/// wall face (|z| < 0.1): {up faces red, wall faces blue}.
std::pair<bool, bool> top_red_walls_blue(const Mold& mold)
{
  const PatternTexture texture = choose_pattern_texture(mold, TextureRequest{});
  bool top_red = true;
  bool walls_blue = true;
  int tops = 0;
  int walls = 0;
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(f, 0));
    const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(f, 1));
    const Eigen::Vector3d c = mold.vertices_mm.row(mold.faces(f, 2));
    const double nz = (b - a).cross(c - a).normalized().z();
    const Eigen::Vector2d uv =
        (mold.corner_uv.row(3 * f) + mold.corner_uv.row(3 * f + 1) + mold.corner_uv.row(3 * f + 2))
            .transpose() /
        3;
    const Eigen::Vector3d rgb = texture.texture.sample(uv);
    if (nz > 0.9) {
      ++tops;
      top_red = top_red && rgb.x() > 0.9 && rgb.z() < 0.1;
    } else if (std::abs(nz) < 0.1) {
      ++walls;
      walls_blue = walls_blue && rgb.z() > 0.9 && rgb.x() < 0.1;
    }
  }
  return {top_red && tops > 0, walls_blue && walls > 0};
}

std::string load_error(const fs::path& path)
{
  try {
    (void)load_mold(path, MoldLoadOptions{}, MachineProfile{});
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

/// The error names the file first and is one line.
void expect_error(const fs::path& path, const std::string& fragment)
{
  const std::string message = load_error(path);
  EXPECT_EQ(message.rfind(path.string() + ": ", 0), 0u) << message;
  EXPECT_NE(message.find(fragment), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

TEST(GltfModel, GlbIsReadInMetresWithYUpAndItsNodeTransforms)
{
  const TempDir dir;
  const Mold mold = load_mold(write_box_glb(dir), MoldLoadOptions{}, MachineProfile{});
  EXPECT_EQ(mold.faces.rows(), 12);
  const Eigen::Vector3d size = extent_mm(mold);
  EXPECT_NEAR(size.x(), 30.0, 1e-4);
  EXPECT_NEAR(size.y(), 20.0, 1e-4) << "glTF z (depth) is machine y";
  EXPECT_NEAR(size.z(), 40.0, 1e-4) << "glTF +Y is up, 0.02 m doubled by the node";
  EXPECT_NEAR(mold.vertices_mm.col(2).minCoeff(), 0.0, 1e-9);
  EXPECT_EQ(mold.placement.units, "m");
  EXPECT_EQ(mold.placement.up, 'y');
  EXPECT_DOUBLE_EQ(mold.placement.scale, 1000.0);
}

TEST(GltfModel, EmbeddedTextureIsRedOnTopAndBlueOnTheWalls)
{
  const TempDir dir;
  const Mold mold = load_mold(write_box_glb(dir), MoldLoadOptions{}, MachineProfile{});
  ASSERT_EQ(mold.corner_uv.rows(), 3 * mold.faces.rows());
  EXPECT_EQ(mold.texture_path, (dir.path() / "box.glb").string() + "#image0");
  EXPECT_FALSE(mold.texture_bytes.empty());
  const auto [top_red, walls_blue] = top_red_walls_blue(mold);
  EXPECT_TRUE(top_red) << "glTF's UV origin is the top-left: v is flipped for the texture lookup";
  EXPECT_TRUE(walls_blue);
  EXPECT_TRUE(model_texture_paths(dir.path() / "box.glb").empty()) << "an embedded image is no file";
}

TEST(GltfModel, GltfWithExternalImageReadsTheFileBesideIt)
{
  const TempDir dir;
  Positions3 v;
  Triangles f;
  testing::gltf_box(0.03, 0.025, 0.02, v, f);
  tinygltf::Model model = testing::textured_gltf(v, f);
  model.images[0].bufferView = -1;
  model.images[0].uri = "tile colours.png";
  const auto png = testing::red_over_blue_png();
  std::ofstream(dir.path() / "tile colours.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  const fs::path path = dir.path() / "tile.gltf";
  testing::write_gltf(model, path, false);
  const Mold mold = load_mold(path, MoldLoadOptions{}, MachineProfile{});
  EXPECT_NEAR(extent_mm(mold).z(), 25.0, 1e-4);
  EXPECT_EQ(mold.texture_path, (dir.path() / "tile colours.png").string());
  const auto [top_red, walls_blue] = top_red_walls_blue(mold);
  EXPECT_TRUE(top_red);
  EXPECT_TRUE(walls_blue);
  EXPECT_EQ(model_texture_paths(path), std::vector<std::string>{(dir.path() / "tile colours.png").string()});

  fs::remove(dir.path() / "tile colours.png");
  expect_error(path, "texture image tile colours.png not found");
}

TEST(GltfModel, UnitsAndUpOptionsOverrideTheFormatsConvention)
{
  const TempDir dir;
  const fs::path path = write_box_glb(dir);
  MoldLoadOptions options;
  options.units = "cm";
  const Mold cm = load_mold(path, options, MachineProfile{});
  EXPECT_NEAR(extent_mm(cm).z(), 0.4, 1e-6) << "0.04 glTF units of 10 mm";
  EXPECT_EQ(cm.placement.up, 'y') << "up stays the format's";
  options.up = 'z';
  const Mold cm_z = load_mold(path, options, MachineProfile{});
  EXPECT_NEAR(extent_mm(cm_z).z(), 0.2, 1e-6) << "glTF z (0.02) is now up";
  EXPECT_EQ(cm_z.placement.units, "cm");
  EXPECT_EQ(cm_z.placement.up, 'z');
}

TEST(GltfModel, PlanOptionsPassUnitsAndUpOnlyWhenGiven)
{
  const MoldLoadOptions defaults = mold_load_options(PlanOptions{});
  EXPECT_FALSE(defaults.units.has_value());
  EXPECT_FALSE(defaults.up.has_value());
  PlanOptions given;
  given.units = "in";
  given.up = "z";
  const MoldLoadOptions load = mold_load_options(given);
  EXPECT_EQ(load.units, "in");
  EXPECT_EQ(load.up, 'z');
}

TEST(GltfModel, TheFormedGlbWritersModelReadsBackAsTheMold)
{
  const TempDir dir;
  FormedSheet formed;
  formed.sheet = testing::grid_sheet(20.0, 4);
  formed.positions_mm.resize(formed.sheet.rest_mm.rows(), 3);
  for (Eigen::Index v = 0; v < formed.sheet.rest_mm.rows(); ++v) {
    formed.positions_mm.row(v) << formed.sheet.rest_mm(v, 0), formed.sheet.rest_mm(v, 1), 3.0;
  }
  const Mold mold = testing::box_mold(-5, 5, -4, 4, 3);
  RgbImage image;
  image.width = 2;
  image.height = 2;
  image.rgb.assign(2 * 2 * 3, 128);
  const fs::path path = dir.path() / "formed.glb";
  write_formed_glb(path.string(), formed, image, Eigen::Vector2d(-10, -10), Eigen::Vector2d(10, 10), mold);

  const detail::MeshSoup soup = detail::read_gltf_file(path, true);
  const auto sheet_vertices = static_cast<std::size_t>(formed.sheet.rest_mm.rows());
  ASSERT_EQ(soup.positions.size(), sheet_vertices + static_cast<std::size_t>(mold.vertices_mm.rows()));
  EXPECT_EQ(soup.triangles.size(),
            static_cast<std::size_t>(formed.sheet.triangles.rows() + mold.faces.rows()));
  // The model (mesh 1): back through glTF's frame to machine mm.
  Positions3 model(mold.vertices_mm.rows(), 3);
  Triangles faces(mold.faces.rows(), 3);
  for (Eigen::Index v = 0; v < model.rows(); ++v) {
    const Eigen::Vector3d p = soup.positions[sheet_vertices + static_cast<std::size_t>(v)];
    model.row(v) << 1000 * p.x(), -1000 * p.z(), 1000 * p.y();
  }
  EXPECT_LT((model - mold.vertices_mm).cwiseAbs().maxCoeff(), 1e-4);
  for (Eigen::Index t = 0; t < faces.rows(); ++t) {
    const auto& tri = soup.triangles[static_cast<std::size_t>(formed.sheet.triangles.rows() + t)];
    faces.row(t) << tri[0] - static_cast<int>(sheet_vertices), tri[1] - static_cast<int>(sheet_vertices),
        tri[2] - static_cast<int>(sheet_vertices);
  }
  EXPECT_EQ(faces, mold.faces);
  EXPECT_EQ(soup.units, "m");
  EXPECT_EQ(soup.up, 'y');
  EXPECT_EQ(soup.corner_uv.size(), 3 * soup.triangles.size()) << "the sheet's UVs, zeros on the model";
}

TEST(GltfModel, WithoutTextureTheModelLoadsAndThePatternSaysSo)
{
  const TempDir dir;
  Positions3 v;
  Triangles f;
  testing::gltf_box(0.03, 0.025, 0.02, v, f);
  tinygltf::Model model = testing::textured_gltf(v, f);
  model.materials[0].pbrMetallicRoughness.baseColorTexture.index = -1;
  model.textures.clear();
  model.images.clear();
  const fs::path path = dir.path() / "plain.glb";
  testing::write_gltf(model, path, true);
  const Mold mold = load_mold(path, MoldLoadOptions{}, MachineProfile{});
  EXPECT_TRUE(mold.texture_path.empty());
  EXPECT_EQ(mold.corner_uv.rows(), 0) << "TEXCOORD_0 is only read for a texture";
  const PatternTexture texture = choose_pattern_texture(mold, TextureRequest{});
  ASSERT_FALSE(texture.notes.empty());
  EXPECT_NE(texture.notes.front().find("plain.glb: no texture"), std::string::npos) << texture.notes.front();
}

TEST(GltfModel, BadFilesGiveOneLineNamingTheFile)
{
  const TempDir dir;
  Positions3 v;
  Triangles f;
  testing::gltf_box(0.03, 0.025, 0.02, v, f);
  auto write = [&](const std::string& name, const auto& change) {
    tinygltf::Model model = testing::textured_gltf(v, f);
    change(model);
    const fs::path path = dir.path() / name;
    testing::write_gltf(model, path, true);
    return path;
  };
  expect_error(write("long_accessor.glb", [](tinygltf::Model& m) { m.accessors[0].count = 100000; }),
               "POSITION of mesh 0 primitive 0 (accessor 0) 100000 elements do not fit in buffer view 0");
  expect_error(write("missing_accessor.glb",
                     [](tinygltf::Model& m) { m.meshes[0].primitives[0].attributes["TEXCOORD_0"] = 9; }),
               "TEXCOORD_0 of mesh 0 primitive 0 refers to accessor 9, but the file has 2");
  expect_error(
      write("vec2_positions.glb", [](tinygltf::Model& m) { m.accessors[0].type = TINYGLTF_TYPE_VEC2; }),
      "has 2 components per element, expected 3");
  expect_error(
      write("lines.glb", [](tinygltf::Model& m) { m.meshes[0].primitives[0].mode = TINYGLTF_MODE_LINE; }),
      "mesh 0 primitive 0 has mode 1 (lines); only triangles make a surface");
  expect_error(write("no_uv.glb",
                     [](tinygltf::Model& m) { m.meshes[0].primitives[0].attributes.erase("TEXCOORD_0"); }),
               "mesh 0 primitive 0 has a base-colour texture but no TEXCOORD_0 attribute");
  expect_error(write("bad_texture.glb", [](tinygltf::Model& m) { m.textures[0].source = 4; }),
               "material 0 ('red top') texture 0 refers to image 4, but the file has 1");
  expect_error(
      write("image_view_outside.glb", [](tinygltf::Model& m) { m.bufferViews[2].byteOffset = 100000; }),
      "image 0 lies outside its buffer (buffer view 2");
  expect_error(write("cycle.glb", [](tinygltf::Model& m) { m.nodes[1].children = {0}; }),
               "node 0 is its own ancestor");
  // tinygltf 2.7 throws std::out_of_range on a .glb buffer of length 0 (a fuzz finding).
  expect_error(write("empty_buffer.glb", [](tinygltf::Model& m) { m.buffers.emplace_back(); }),
               "buffer 1 needs a byteLength of at least 1 (glTF 2.0), found");
  // tinygltf 2.7 copies a BIN chunk up to 8 bytes past the file when its length leaves out the
  // chunk header (a fuzz finding): a valid box with its BIN length 4 bytes too long.
  {
    std::ifstream in(write_box_glb(dir, "long_bin.glb"), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::uint32_t json = 0;
    std::uint32_t bin = 0;
    std::memcpy(&json, bytes.data() + 12, 4);  // little-endian, as is the host
    std::memcpy(&bin, bytes.data() + 20 + json, 4);
    bin += 4;
    std::memcpy(bytes.data() + 20 + json, &bin, 4);
    expect_error(dir.write("long_bin.glb", bytes), "the .glb's BIN chunk declares");
  }
  expect_error(dir.write("text.glb", "not a glb at all"), "cannot read the file as glTF 2.0");
  expect_error(dir.write("empty_object.gltf", "{}"), "cannot read the file as glTF 2.0");
}

TEST(ThreeMfModel, TexturedBoxInMillimetresWithZUp)
{
  const TempDir dir;
  Positions3 v;
  Triangles f;
  test_meshes::box(30, 20, 40, v, f);
  const fs::path path = dir.path() / "box.3mf";
  testing::write_textured_3mf(path, v, f, "mm", Eigen::Vector3d(100, 100, 5));
  const Mold mold = load_mold(path, MoldLoadOptions{}, MachineProfile{});
  EXPECT_EQ(mold.faces.rows(), 12);
  const Eigen::Vector3d size = extent_mm(mold);
  EXPECT_NEAR(size.x(), 30.0, 1e-4);
  EXPECT_NEAR(size.y(), 20.0, 1e-4);
  EXPECT_NEAR(size.z(), 40.0, 1e-4);
  EXPECT_EQ(mold.placement.units, "mm");
  EXPECT_EQ(mold.placement.up, 'z');
  EXPECT_EQ(mold.texture_path, path.string() + "#/3D/Textures/colours.png");
  ASSERT_EQ(mold.corner_uv.rows(), 3 * mold.faces.rows());
  const auto [top_red, walls_blue] = top_red_walls_blue(mold);
  EXPECT_TRUE(top_red);
  EXPECT_TRUE(walls_blue);
}

TEST(ThreeMfModel, TheUnitAttributeScalesAndUnitsOverrides)
{
  const TempDir dir;
  Positions3 v;
  Triangles f;
  test_meshes::box(3, 2, 4, v, f);
  const fs::path path = dir.path() / "box_cm.3mf";
  testing::write_textured_3mf(path, v, f, "cm", Eigen::Vector3d::Zero(), false);
  const Mold cm = load_mold(path, MoldLoadOptions{}, MachineProfile{});
  EXPECT_NEAR(extent_mm(cm).z(), 40.0, 1e-4);
  EXPECT_EQ(cm.placement.units, "cm");
  EXPECT_EQ(cm.corner_uv.rows(), 0) << "no texture, no UVs";
  MoldLoadOptions options;
  options.units = "mm";
  EXPECT_NEAR(extent_mm(load_mold(path, options, MachineProfile{})).z(), 4.0, 1e-4);
}

TEST(ThreeMfModel, NotAPackageGivesOneLineNamingTheFile)
{
  const TempDir dir;
  expect_error(dir.write("text.3mf", "PK not really a zip"), "cannot read the file as 3MF");
}

}  // namespace
}  // namespace thermoform::sim
