#pragma once
// Textures for the pattern: decoded images (PNG, JPEG), a solid color, and
// the calibration grid (Fig. 12). Colors are linear-in-value RGB in [0, 1].

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace thermoform::sim {

/// An RGB image, row 0 at the top. UV (0, 0) is the bottom-left corner (OBJ convention).
class Texture {
 public:
  Texture() = default;
  /// `rgb` holds width * height * 3 bytes, rows top to bottom.
  Texture(int width, int height, std::vector<std::uint8_t> rgb, std::string source);

  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  [[nodiscard]] const std::string& source() const { return source_; }
  [[nodiscard]] bool empty() const { return width_ == 0 || height_ == 0; }

  /// Bilinear color at `uv`; UVs outside [0, 1] wrap (repeat) and set
  /// `*wrapped` if given. Returns RGB in [0, 1].
  [[nodiscard]] Eigen::Vector3d sample(Eigen::Vector2d uv, bool* wrapped = nullptr) const;

  /// The texel at column x, row y (row 0 at the top), RGB in [0, 1].
  [[nodiscard]] Eigen::Vector3d texel(int x, int y) const;

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<std::uint8_t> rgb_;
  std::string source_;
};

/// The largest texture accepted, in pixels (64 Mi: 8192 x 8192, 192 MiB as RGB).
inline constexpr std::uint64_t max_texture_pixels = std::uint64_t{64} * 1024 * 1024;

/// Decodes a PNG or JPEG file (chosen by its first bytes, not its name).
/// Throws InputError naming the file for a missing, unreadable, zero-size, larger
/// than max_texture_pixels or undecodable image, or a format other than PNG and JPEG.
[[nodiscard]] Texture load_texture(const std::string& path);

/// Decodes an encoded PNG or JPEG held in memory (a texture embedded in a model file); `name` stands
/// for the file in errors and in Texture::source(). Throws InputError as load_texture().
[[nodiscard]] Texture decode_texture(std::span<const std::uint8_t> bytes, const std::string& name);

/// A 1 x 1 texture of one color; `rgb` components in [0, 1].
[[nodiscard]] Texture solid_texture(const Eigen::Vector3d& rgb);

/// Parses a color option: "#rrggbb", "rrggbb" or "r,g,b" with 0..255 parts.
/// Throws InputError naming `option` on anything else.
[[nodiscard]] Eigen::Vector3d parse_color(const std::string& text, const std::string& option = "--color");

/// The calibration grid: `cells` x `cells` white squares separated by black
/// lines `line_fraction` of a cell wide (centred on the cell borders i / cells
/// in UV), `pixels` x `pixels` texels.
[[nodiscard]] Texture grid_texture(int cells = 10, double line_fraction = 0.08, int pixels = 1000);

}  // namespace thermoform::sim
