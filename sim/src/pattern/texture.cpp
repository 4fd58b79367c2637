#include "pattern/texture.hpp"

#include <fmt/format.h>
#include <jpeglib.h>
#include <png.h>

#include <array>
#include <cmath>
#include <csetjmp>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <span>

#include "thermoform/sim/errors.hpp"

namespace thermoform::sim {

Texture::Texture(int width, int height, std::vector<std::uint8_t> rgb, std::string source)
    : width_(width), height_(height), rgb_(std::move(rgb)), source_(std::move(source))
{
}

Eigen::Vector3d Texture::texel(int x, int y) const
{
  const std::size_t i = (static_cast<std::size_t>(y) * width_ + x) * 3;
  return Eigen::Vector3d(rgb_[i], rgb_[i + 1], rgb_[i + 2]) / 255.0;
}

Eigen::Vector3d Texture::sample(Eigen::Vector2d uv, bool* wrapped) const
{
  constexpr double kSlack = 1e-9;
  if (wrapped != nullptr &&
      (uv.x() < -kSlack || uv.x() > 1 + kSlack || uv.y() < -kSlack || uv.y() > 1 + kSlack)) {
    *wrapped = true;
  }
  const double u = uv.x() - std::floor(uv.x());
  const double v = uv.y() - std::floor(uv.y());
  const double fx = u * width_ - 0.5;
  const double fy = (1.0 - v) * height_ - 0.5;
  const double x0f = std::floor(fx);
  const double y0f = std::floor(fy);
  const double ax = fx - x0f;
  const double ay = fy - y0f;
  auto wrap = [](int i, int n) { return ((i % n) + n) % n; };
  const int x0 = wrap(static_cast<int>(x0f), width_);
  const int x1 = wrap(static_cast<int>(x0f) + 1, width_);
  const int y0 = wrap(static_cast<int>(y0f), height_);
  const int y1 = wrap(static_cast<int>(y0f) + 1, height_);
  return (1 - ay) * ((1 - ax) * texel(x0, y0) + ax * texel(x1, y0)) +
         ay * ((1 - ax) * texel(x0, y1) + ax * texel(x1, y1));
}

namespace {

/// Throws InputError when the header declares more pixels than a texture may have: a few bytes of
/// file must not make the loader allocate gigabytes (a fuzz finding).
void check_texture_size(const std::string& path, std::uint64_t width, std::uint64_t height)
{
  if (width * height > max_texture_pixels) {
    throw InputError(fmt::format("{}: texture is {} x {} pixels, more than the limit of {} megapixels", path,
                                 width, height, max_texture_pixels / (1024 * 1024)));
  }
}

Texture decode_png(std::span<const std::uint8_t> bytes, const std::string& path)
{
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_memory(&image, bytes.data(), bytes.size()) == 0) {
    throw InputError(fmt::format("{}: unreadable PNG ({})", path, image.message));
  }
  image.format = PNG_FORMAT_RGB;
  if (static_cast<std::uint64_t>(image.width) * image.height > max_texture_pixels) {
    png_image_free(&image);
    check_texture_size(path, image.width, image.height);
  }
  if (image.width == 0 || image.height == 0) {
    png_image_free(&image);
    throw InputError(fmt::format("{}: texture has zero size", path));
  }
  std::vector<std::uint8_t> rgb(PNG_IMAGE_SIZE(image));
  if (png_image_finish_read(&image, nullptr, rgb.data(), 0, nullptr) == 0) {
    const std::string message = image.message;
    png_image_free(&image);
    throw InputError(fmt::format("{}: unreadable PNG ({})", path, message));
  }
  return Texture(static_cast<int>(image.width), static_cast<int>(image.height), std::move(rgb), path);
}

struct JpegError {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  std::array<char, JMSG_LENGTH_MAX> message;
};

void jpeg_error_exit(j_common_ptr info)
{
  auto* error = reinterpret_cast<JpegError*>(info->err);
  (*info->err->format_message)(info, error->message.data());
  std::longjmp(error->jump, 1);
}

// Kept free of C++ objects with destructors between setjmp and longjmp.
bool read_jpeg_rows(std::span<const std::uint8_t> bytes, JpegError& error, jpeg_decompress_struct& info,
                    std::vector<std::uint8_t>& rgb, int& width, int& height)
{
  info.err = jpeg_std_error(&error.manager);
  error.manager.error_exit = jpeg_error_exit;
  error.manager.output_message = [](j_common_ptr) {};  // warnings (e.g. a short file) are not fatal
  if (setjmp(error.jump) != 0) {
    jpeg_destroy_decompress(&info);
    return false;
  }
  jpeg_create_decompress(&info);
  jpeg_mem_src(&info, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&info, TRUE);
  if (static_cast<std::uint64_t>(info.image_width) * info.image_height > max_texture_pixels) {
    width = static_cast<int>(info.image_width);
    height = static_cast<int>(info.image_height);
    jpeg_destroy_decompress(&info);
    return true;  // the caller sees the size and an empty image
  }
  info.out_color_space = JCS_RGB;
  jpeg_start_decompress(&info);
  width = static_cast<int>(info.output_width);
  height = static_cast<int>(info.output_height);
  rgb.resize(static_cast<std::size_t>(width) * height * 3);
  while (info.output_scanline < info.output_height) {
    JSAMPROW row = rgb.data() + static_cast<std::size_t>(info.output_scanline) * width * 3;
    jpeg_read_scanlines(&info, &row, 1);
  }
  jpeg_finish_decompress(&info);
  jpeg_destroy_decompress(&info);
  return true;
}

Texture decode_jpeg(std::span<const std::uint8_t> bytes, const std::string& path)
{
  JpegError error{};
  jpeg_decompress_struct info{};
  std::vector<std::uint8_t> rgb;
  int width = 0;
  int height = 0;
  if (!read_jpeg_rows(bytes, error, info, rgb, width, height)) {
    throw InputError(fmt::format("{}: unreadable JPEG ({})", path, error.message.data()));
  }
  check_texture_size(path, static_cast<std::uint64_t>(width), static_cast<std::uint64_t>(height));
  if (width == 0 || height == 0) {
    throw InputError(fmt::format("{}: texture has zero size", path));
  }
  return Texture(width, height, std::move(rgb), path);
}

}  // namespace

Texture decode_texture(std::span<const std::uint8_t> bytes, const std::string& name)
{
  if (bytes.empty()) {
    throw InputError(fmt::format("{}: texture file is empty", name));
  }
  if (bytes.size() >= 4 && bytes[0] == 0x89 && bytes[1] == 'P' && bytes[2] == 'N' && bytes[3] == 'G') {
    return decode_png(bytes, name);
  }
  if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) {
    return decode_jpeg(bytes, name);
  }
  throw InputError(fmt::format("{}: texture is neither PNG nor JPEG", name));
}

Texture load_texture(const std::string& path)
{
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) {
    throw InputError(fmt::format("{}: texture not found", path));
  }
  if (std::filesystem::file_size(path, error) == 0) {
    throw InputError(fmt::format("{}: texture file is empty", path));
  }
  std::ifstream in(path, std::ios::binary);
  const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (in.bad()) {
    throw InputError(fmt::format("{}: cannot read texture", path));
  }
  return decode_texture(bytes, path);
}

Texture solid_texture(const Eigen::Vector3d& rgb)
{
  std::vector<std::uint8_t> texel(3);
  for (int c = 0; c < 3; ++c) {
    texel[c] = static_cast<std::uint8_t>(std::lround(std::clamp(rgb[c], 0.0, 1.0) * 255.0));
  }
  return Texture(1, 1, std::move(texel), "solid color");
}

Eigen::Vector3d parse_color(const std::string& text, const std::string& option)
{
  auto fail = [&] {
    return InputError(
        fmt::format("{}: '{}' is not a color (use #rrggbb or r,g,b with 0..255)", option, text));
  };
  std::string hex = text;
  if (!hex.empty() && hex.front() == '#') {
    hex.erase(0, 1);
  }
  if (hex.size() == 6 && hex.find_first_not_of("0123456789abcdefABCDEF") == std::string::npos) {
    const unsigned long value = std::stoul(hex, nullptr, 16);
    return Eigen::Vector3d((value >> 16) & 0xFF, (value >> 8) & 0xFF, value & 0xFF) / 255.0;
  }
  Eigen::Vector3d rgb;
  int parts = 0;
  std::size_t start = 0;
  std::size_t end = 0;
  while (parts < 3) {
    end = text.find(',', start);
    const std::string part = text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (part.empty() || part.find_first_not_of("0123456789 ") != std::string::npos || part.size() > 5) {
      throw fail();
    }
    const int value = std::stoi(part);
    if (value > 255) {
      throw fail();
    }
    rgb[parts++] = value / 255.0;
    if (end == std::string::npos) {
      break;
    }
    start = end + 1;
  }
  if (parts != 3 || end != std::string::npos) {
    throw fail();
  }
  return rgb;
}

Texture grid_texture(int cells, double line_fraction, int pixels)
{
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(pixels) * pixels * 3, 255);
  const double half_line = line_fraction / cells / 2.0;
  auto on_line = [&](int i) {
    const double t = (i + 0.5) / pixels * cells;
    return std::abs(t - std::round(t)) / cells < half_line;
  };
  for (int y = 0; y < pixels; ++y) {
    for (int x = 0; x < pixels; ++x) {
      if (on_line(x) || on_line(y)) {
        const std::size_t i = (static_cast<std::size_t>(y) * pixels + x) * 3;
        rgb[i] = rgb[i + 1] = rgb[i + 2] = 0;
      }
    }
  }
  return Texture(pixels, pixels, std::move(rgb), "calibration grid");
}

}  // namespace thermoform::sim
