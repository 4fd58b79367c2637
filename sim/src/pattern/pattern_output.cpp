#include "pattern/pattern_output.hpp"

#include <cairo-pdf.h>
#include <cairo.h>
#include <fmt/format.h>
#include <png.h>
#include <tiffio.h>

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <system_error>

#include "thermoform/sim/errors.hpp"

#include "output/output_file.hpp"

namespace thermoform::sim {
namespace {

std::vector<std::uint8_t> pass_rgb(const Pattern& pattern, int pass)
{
  const std::size_t n = static_cast<std::size_t>(pattern.width_px) * pattern.height_px;
  std::vector<std::uint8_t> rgb(3 * n, 255);
  for (std::size_t i = 0; i < n; ++i) {
    if (pattern.covered[i] == 0) {
      continue;
    }
    const Eigen::Vector3d c =
        cmyk_to_rgb({pattern.pass_density(i, 0, pass), pattern.pass_density(i, 1, pass),
                     pattern.pass_density(i, 2, pass), pattern.pass_density(i, 3, pass)});
    for (int k = 0; k < 3; ++k) {
      rgb[3 * i + k] = static_cast<std::uint8_t>(std::lround(c[k] * 255.0));
    }
  }
  return rgb;
}

// libpng reports errors by longjmp; nothing with a destructor lives in this frame.
bool encode_png(std::FILE* file, int width, int height, double dpi, const std::uint8_t* rgb)
{
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (png == nullptr) {
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png)) != 0) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  const auto per_metre = static_cast<png_uint_32>(std::lround(dpi / 0.0254));
  png_set_pHYs(png, info, per_metre, per_metre, PNG_RESOLUTION_METER);
  png_write_info(png, info);
  for (int y = 0; y < height; ++y) {
    png_write_row(png, rgb + static_cast<std::size_t>(y) * width * 3);
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

void check_cairo(cairo_status_t status, const std::string& path)
{
  if (status != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error(fmt::format("{}: cannot write ({})", path, cairo_status_to_string(status)));
  }
}

}  // namespace

void write_pattern_png(const std::string& path, const Pattern& pattern, int pass)
{
  const std::vector<std::uint8_t> rgb = pass_rgb(pattern, pass);
  detail::PendingFile pending(path);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(pending.temp_path().c_str(), "wb"),
                                                       &std::fclose);
  if (!file || !encode_png(file.get(), pattern.width_px, pattern.height_px, pattern.dpi, rgb.data())) {
    throw std::runtime_error(fmt::format("{}: cannot write PNG", path));
  }
  if (std::fclose(file.release()) != 0) {
    throw std::runtime_error(fmt::format("{}: cannot write PNG", path));
  }
  pending.commit();
}

std::vector<std::string> remove_stale_pass_tiffs(const std::string& dir, int passes)
{
  namespace fs = std::filesystem;
  std::vector<std::string> removed;
  std::error_code ec;
  const std::string prefix = "pattern_pass_", suffix = ".tiff";
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() <= prefix.size() + suffix.size() || name.rfind(prefix, 0) != 0 ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
      continue;
    }
    const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    if (digits.size() > 9 || digits.front() == '0' ||
        digits.find_first_not_of("0123456789") != std::string::npos) {
      continue;
    }
    if (std::stoi(digits) <= passes || !entry.is_regular_file(ec)) {
      continue;
    }
    if (fs::remove(entry.path(), ec)) {
      removed.push_back(entry.path().string());
    }
    if (ec) {
      throw InputError(
          fmt::format("{}: cannot remove the stale pass ({})", entry.path().string(), ec.message()));
    }
  }
  if (ec) {
    throw InputError(fmt::format("{}: cannot list the output directory ({})", dir, ec.message()));
  }
  return removed;
}

std::vector<std::string> write_pattern_tiffs(const std::string& dir, const Pattern& pattern)
{
  std::vector<std::string> paths;
  const int w = pattern.width_px;
  std::vector<std::uint8_t> row(static_cast<std::size_t>(w) * 4);
  for (int pass = 1; pass <= pattern.passes; ++pass) {
    const std::string path =
        (std::filesystem::path(dir) / fmt::format("pattern_pass_{}.tiff", pass)).string();
    detail::PendingFile pending(path);
    TIFF* tiff = TIFFOpen(pending.temp_path().c_str(), "w");
    if (tiff == nullptr) {
      throw std::runtime_error(fmt::format("{}: cannot write TIFF", path));
    }
    TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, static_cast<std::uint32_t>(w));
    TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, static_cast<std::uint32_t>(pattern.height_px));
    TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, 4);
    TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, 8);
    TIFFSetField(tiff, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_SEPARATED);
    TIFFSetField(tiff, TIFFTAG_INKSET, INKSET_CMYK);
    TIFFSetField(tiff, TIFFTAG_COMPRESSION, COMPRESSION_LZW);
    TIFFSetField(tiff, TIFFTAG_RESOLUTIONUNIT, RESUNIT_INCH);
    TIFFSetField(tiff, TIFFTAG_XRESOLUTION, static_cast<float>(pattern.dpi));
    TIFFSetField(tiff, TIFFTAG_YRESOLUTION, static_cast<float>(pattern.dpi));
    TIFFSetField(tiff, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(tiff, 0));
    const std::string description = fmt::format("thermoform pattern, pass {} of {}", pass, pattern.passes);
    TIFFSetField(tiff, TIFFTAG_IMAGEDESCRIPTION, description.c_str());
    bool ok = true;
    for (int y = 0; y < pattern.height_px && ok; ++y) {
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        for (int c = 0; c < 4; ++c) {
          const float d = pattern.covered[i] != 0 ? pattern.pass_density(i, c, pass) : 0.0f;
          row[4 * x + c] = static_cast<std::uint8_t>(std::lround(d * 255.0f));
        }
      }
      ok = TIFFWriteScanline(tiff, row.data(), static_cast<std::uint32_t>(y), 0) == 1;
    }
    TIFFClose(tiff);
    if (!ok) {
      throw std::runtime_error(fmt::format("{}: cannot write TIFF", path));
    }
    pending.commit();
    paths.push_back(path);
  }
  return paths;
}

void write_pattern_pdf(const std::string& path, const Pattern& pattern, const std::string& title)
{
  constexpr double kPtPerMm = 72.0 / 25.4;
  detail::PendingFile pending(path);
  cairo_surface_t* pdf = cairo_pdf_surface_create(pending.temp_path().c_str(), kA4WidthPt, kA4HeightPt);
  check_cairo(cairo_surface_status(pdf), path);
  cairo_t* cr = cairo_create(pdf);
  const double w_pt = pattern.width_mm() * kPtPerMm;
  const double h_pt = pattern.height_mm() * kPtPerMm;
  const double x0 = (kA4WidthPt - w_pt) / 2.0;
  const double y0 = (kA4HeightPt - h_pt) / 2.0;
  for (int pass = 1; pass <= pattern.passes; ++pass) {
    const std::vector<std::uint8_t> rgb = pass_rgb(pattern, pass);
    cairo_surface_t* image =
        cairo_image_surface_create(CAIRO_FORMAT_RGB24, pattern.width_px, pattern.height_px);
    cairo_surface_flush(image);
    unsigned char* data = cairo_image_surface_get_data(image);
    const int stride = cairo_image_surface_get_stride(image);
    for (int y = 0; y < pattern.height_px; ++y) {
      auto* out = reinterpret_cast<std::uint32_t*>(data + static_cast<std::ptrdiff_t>(y) * stride);
      for (int x = 0; x < pattern.width_px; ++x) {
        const std::size_t i = 3 * (static_cast<std::size_t>(y) * pattern.width_px + x);
        out[x] = (static_cast<std::uint32_t>(rgb[i]) << 16) | (static_cast<std::uint32_t>(rgb[i + 1]) << 8) |
                 rgb[i + 2];
      }
    }
    cairo_surface_mark_dirty(image);
    // Exactly 1:1: one pixel is 72 / dpi points.
    cairo_save(cr);
    cairo_translate(cr, x0, y0);
    cairo_scale(cr, 72.0 / pattern.dpi, 72.0 / pattern.dpi);
    cairo_set_source_surface(cr, image, 0, 0);
    cairo_pattern_set_filter(cairo_get_source(cr), CAIRO_FILTER_NEAREST);
    cairo_paint(cr);
    cairo_restore(cr);
    cairo_surface_destroy(image);

    // Crop marks: L-shaped corner marks 1 mm off the clip's inner boundary.
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 0.25);
    const double gap = 1.0 * kPtPerMm;
    const double len = 5.0 * kPtPerMm;
    for (int corner = 0; corner < 4; ++corner) {
      const double cx = (corner & 1) ? x0 + w_pt : x0;
      const double cy = (corner & 2) ? y0 + h_pt : y0;
      const double sx = (corner & 1) ? 1.0 : -1.0;
      const double sy = (corner & 2) ? 1.0 : -1.0;
      cairo_move_to(cr, cx + sx * gap, cy);
      cairo_line_to(cr, cx + sx * (gap + len), cy);
      cairo_move_to(cr, cx, cy + sy * gap);
      cairo_line_to(cr, cx, cy + sy * (gap + len));
    }
    cairo_stroke(cr);
    // Registration mark: a circle with a cross, centred 5 mm below the pattern.
    const double rx = x0 + w_pt / 2.0;
    const double ry = y0 + h_pt + 5.0 * kPtPerMm;
    const double r = 2.0 * kPtPerMm;
    cairo_new_sub_path(cr);
    cairo_arc(cr, rx, ry, r, 0, 2 * M_PI);
    cairo_move_to(cr, rx - 1.5 * r, ry);
    cairo_line_to(cr, rx + 1.5 * r, ry);
    cairo_move_to(cr, rx, ry - 1.5 * r);
    cairo_line_to(cr, rx, ry + 1.5 * r);
    cairo_stroke(cr);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, 8.0);
    cairo_move_to(cr, x0, y0 - 8.0 * kPtPerMm);
    const std::string label =
        fmt::format("{}  pass {}/{}  {:.0f} x {:.0f} mm at {:.0f} dpi, print at 100 %", title, pass,
                    pattern.passes, pattern.width_mm(), pattern.height_mm(), pattern.dpi);
    cairo_show_text(cr, label.c_str());
    cairo_show_page(cr);
  }
  cairo_destroy(cr);
  cairo_surface_finish(pdf);
  const cairo_status_t status = cairo_surface_status(pdf);
  cairo_surface_destroy(pdf);
  check_cairo(status, path);
  pending.commit();
}

}  // namespace thermoform::sim
