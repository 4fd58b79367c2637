#include "pattern/texture.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "mesh/mold_loader.hpp"
#include "pattern/pattern.hpp"
#include "pattern/pattern_output.hpp"
#include "support/mold_test_meshes.hpp"
#include "support/pattern_support.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name)
{
  const fs::path dir = fs::path(THERMOFORM_BINARY_DIR) / "texture_test";
  fs::create_directories(dir);
  return dir / name;
}

const fs::path kSpider = test_meshes::shared_meshes_dir() / "spider";

void expect_input_error(const std::string& path, const std::string& fragment)
{
  try {
    (void)load_texture(path);
    FAIL() << path << ": expected an InputError";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
  }
}

// A 2 x 1 pattern, red then blue, written by the pattern PNG writer.
fs::path two_pixel_png()
{
  Pattern p;
  p.width_px = 2;
  p.height_px = 1;
  p.cmyk = {0, 1, 1, 0, 1, 1, 0, 0};
  p.covered = {1, 1};
  const fs::path path = scratch("two_pixels.png");
  write_pattern_png(path.string(), p);
  return path;
}

TEST(TextureInput, PngDecodesToItsPixels)
{
  const Texture t = load_texture(two_pixel_png().string());
  ASSERT_EQ(t.width(), 2);
  ASSERT_EQ(t.height(), 1);
  EXPECT_TRUE(t.texel(0, 0).isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(t.texel(1, 0).isApprox(Eigen::Vector3d(0, 0, 1)));
}

TEST(TextureInput, BilinearSamplingAndWrapping)
{
  const Texture t = load_texture(two_pixel_png().string());
  bool wrapped = false;
  // Texel centres are at u = 0.25 and 0.75; halfway is the mean.
  EXPECT_TRUE(t.sample({0.25, 0.5}, &wrapped).isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(t.sample({0.5, 0.5}, &wrapped).isApprox(Eigen::Vector3d(0.5, 0, 0.5)));
  EXPECT_FALSE(wrapped);
  EXPECT_TRUE(t.sample({1.75, 0.5}, &wrapped).isApprox(Eigen::Vector3d(0, 0, 1)));
  EXPECT_TRUE(wrapped);
  wrapped = false;
  EXPECT_TRUE(t.sample({-0.75, 3.5}, &wrapped).isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(wrapped);
}

TEST(TextureInput, JpegDecodes)
{
  SKIP_WITHOUT_SHARED_FILE(kSpider / "SpiderTex.jpg");
  const Texture t = load_texture((kSpider / "SpiderTex.jpg").string());
  EXPECT_GT(t.width(), 0);
  EXPECT_GT(t.height(), 0);
  const Eigen::Vector3d c = t.sample({0.5, 0.5});
  EXPECT_TRUE((c.array() >= 0.0).all() && (c.array() <= 1.0).all());
}

TEST(TextureInput, SpiderWithWindowsPathMtlLoadsItsTexture)
{
  SKIP_WITHOUT_SHARED_FILE(kSpider / "spider.obj");
  // The MTL says map_Kd .\SpiderTex.jpg; the loader resolves it beside the .mtl.
  const std::vector<std::string> textures = model_texture_paths(kSpider / "spider.obj");
  bool spider_texture = false;
  for (const std::string& path : textures) {
    spider_texture = spider_texture || fs::path(path).filename() == "SpiderTex.jpg";
    const Texture t = load_texture(path);
    EXPECT_GT(t.width(), 0) << path;
    EXPECT_GT(t.height(), 0) << path;
  }
  EXPECT_TRUE(spider_texture);
}

TEST(TextureInput, BadTexturesAreOneLineErrors)
{
  expect_input_error(scratch("does_not_exist.png").string(), "not found");
  const fs::path empty = scratch("empty.png");
  std::ofstream(empty).close();
  expect_input_error(empty.string(), "empty");
  const fs::path text = scratch("text.jpg");
  std::ofstream(text) << "this is not an image";
  expect_input_error(text.string(), "neither PNG nor JPEG");
  // A PNG cut after its header and a JPEG cut after 200 bytes.
  const fs::path png = two_pixel_png();
  std::string bytes((std::istreambuf_iterator<char>(std::ifstream(png, std::ios::binary).rdbuf())), {});
  const fs::path cut_png = scratch("cut.png");
  std::ofstream(cut_png, std::ios::binary) << bytes.substr(0, 20);
  expect_input_error(cut_png.string(), "unreadable PNG");
  const fs::path cut_jpeg = scratch("cut.jpg");
  std::ofstream(cut_jpeg, std::ios::binary) << "\xFF\xD8\xFF\xE0" << std::string(196, '\0');
  expect_input_error(cut_jpeg.string(), "unreadable JPEG");
  const fs::path dir = scratch("a_directory.png");
  fs::create_directories(dir);
  expect_input_error(dir.string(), "not found");
}

TEST(TextureInput, ColorsParse)
{
  EXPECT_TRUE(parse_color("#ff8000").isApprox(Eigen::Vector3d(1.0, 128 / 255.0, 0.0)));
  EXPECT_TRUE(parse_color("0,255,51").isApprox(Eigen::Vector3d(0.0, 1.0, 0.2)));
  for (const char* bad : {"", "#ff80", "red", "1,2", "1,2,3,4", "256,0,0", "-1,0,0"}) {
    EXPECT_THROW((void)parse_color(bad), InputError) << bad;
  }
}

TEST(TextureInput, GridHasLinesOnCellBorders)
{
  const Texture g = grid_texture(10, 0.1, 1000);
  EXPECT_LT(g.sample({0.0, 0.55}).x(), 0.01);
  EXPECT_LT(g.sample({0.3, 0.55}).x(), 0.01);
  EXPECT_GT(g.sample({0.35, 0.55}).x(), 0.99);
  EXPECT_GT(g.sample({0.35, 0.45}).x(), 0.99);
}

TEST(TextureInput, ChoiceFollowsTheRequestAndTheModel)
{
  Mold no_uv = testing::box_mold(-10, 10, -10, 10, 5);
  no_uv.source_path = "box.stl";
  // A texture for a model without UVs: an error that names the model.
  TextureRequest with_texture;
  with_texture.texture_path = two_pixel_png().string();
  try {
    (void)choose_pattern_texture(no_uv, with_texture);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("box.stl: has no texture coordinates"), std::string::npos)
        << e.what();
  }
  no_uv.texture_path = with_texture.texture_path;
  EXPECT_THROW((void)choose_pattern_texture(no_uv, TextureRequest{}), InputError);
  no_uv.texture_path.clear();
  // The grid falls back to the top-view projection, and says so.
  TextureRequest grid;
  grid.grid = true;
  const PatternTexture g = choose_pattern_texture(no_uv, grid);
  EXPECT_TRUE(g.planar_uv);
  EXPECT_EQ(g.notes.size(), 1u);
  EXPECT_DOUBLE_EQ(g.planar_side_mm, 20.0);
  // No texture anywhere: the default solid color, noted.
  const PatternTexture solid = choose_pattern_texture(no_uv, TextureRequest{});
  EXPECT_EQ(solid.texture.width(), 1);
  EXPECT_EQ(solid.notes.size(), 1u);
  // A textured model with UVs uses its own texture, unless --color overrides it.
  Mold cone = testing::truncated_cone_mold(10, 5, 8, 16);
  cone.texture_path = with_texture.texture_path;
  EXPECT_EQ(choose_pattern_texture(cone, TextureRequest{}).texture.width(), 2);
  TextureRequest color;
  color.color = Eigen::Vector3d(0.0, 1.0, 0.0);
  EXPECT_TRUE(choose_pattern_texture(cone, color).texture.texel(0, 0).isApprox(Eigen::Vector3d(0, 1, 0)));
  // The model's own texture missing: an error naming it.
  cone.texture_path = scratch("missing_tex.jpg").string();
  EXPECT_THROW((void)choose_pattern_texture(cone, TextureRequest{}), InputError);
}

}  // namespace
TEST(Texture, HeadersDeclaringGigapixelsAreRejectedBeforeDecoding)
{
  // Fuzz finding: 163 bytes of JPEG whose header asks for a multi-gigabyte image.
  const fs::path jpeg = fs::path(THERMOFORM_SOURCE_DIR) /
                        "tests/fuzz/regressions/fuzz_texture/jpeg-header-declares-gigapixels.jpg";
  expect_input_error(jpeg.string(), "more than the limit of 64 megapixels");
  // A PNG header of 100000 x 100000 pixels with no image data.
  std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + std::string("\0\0\0\x0dIHDR", 8) +
                    std::string("\0\x01\x86\xa0\0\x01\x86\xa0\x08\x02\0\0\0", 13) +
                    std::string("\0\0\0\0", 4);
  // IHDR's CRC, computed over type and data, so that libpng reads the header.
  std::uint32_t crc = 0xffffffffU;
  for (std::size_t i = 12; i < 12 + 4 + 13; ++i) {
    crc ^= static_cast<unsigned char>(png[i]);
    for (int k = 0; k < 8; ++k) {
      crc = (crc >> 1) ^ (0xedb88320U & (0U - (crc & 1U)));
    }
  }
  crc ^= 0xffffffffU;
  for (int k = 0; k < 4; ++k) {
    png[29 + static_cast<std::size_t>(k)] = static_cast<char>((crc >> (24 - 8 * k)) & 0xff);
  }
  // libpng's header read goes on to the first IDAT: an empty one and IEND (their CRCs are constants).
  png += std::string("\0\0\0\0IDAT\x35\xaf\x06\x1e", 12) + std::string("\0\0\0\0IEND\xae\x42\x60\x82", 12);
  const fs::path big = scratch("big.png");
  std::ofstream(big, std::ios::binary) << png;
  expect_input_error(big.string(), "texture is 100000 x 100000 pixels, more than the limit of 64 megapixels");
}

}  // namespace thermoform::sim
