// Generated molds. Each is built as a closed mesh and then goes through place_mold(), so it
// gets the same validation and placement as a loaded file.

#include "mesh/mold_shapes.hpp"

#include <fmt/format.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <stdexcept>

namespace thermoform::sim {
namespace {

void require_positive(double value, const char* what)
{
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw std::invalid_argument(fmt::format("{} must be a positive finite number, got {}", what, value));
  }
}

/// Depth of a spherical cap dent (rim radius a, centre depth d) at distance r from its axis.
double cap_height(double r, double a, double d)
{
  if (r >= a) {
    return 0.0;
  }
  const double sphere_radius = (a * a + d * d) / (2.0 * d);
  return std::sqrt(sphere_radius * sphere_radius - r * r) - (sphere_radius - d);
}

/// A box whose top face is the height field height + relief(x, y) on a regular grid of edge <= spacing.
Mold make_height_field_block(double size_x_mm, double size_y_mm, double height_mm, double spacing_mm,
                             const std::function<double(double, double)>& relief,
                             const MachineProfile& machine, const std::string& name)
{
  const int nx = std::max(1, static_cast<int>(std::ceil(size_x_mm / spacing_mm)));
  const int ny = std::max(1, static_cast<int>(std::ceil(size_y_mm / spacing_mm)));
  const auto top_count = static_cast<Eigen::Index>(nx + 1) * (ny + 1);
  const int perimeter = 2 * (nx + ny);
  Positions3 vertices(top_count + perimeter + 1, 3);
  auto top = [&](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const double x = -0.5 * size_x_mm + size_x_mm * i / nx;
      const double y = -0.5 * size_y_mm + size_y_mm * j / ny;
      vertices.row(top(i, j)) << x, y, height_mm + relief(x, y);
    }
  }
  // The top grid's border, counter-clockwise seen from above.
  std::vector<int> border;
  border.reserve(static_cast<std::size_t>(perimeter));
  for (int i = 0; i < nx; ++i) {
    border.push_back(top(i, 0));
  }
  for (int j = 0; j < ny; ++j) {
    border.push_back(top(nx, j));
  }
  for (int i = nx; i > 0; --i) {
    border.push_back(top(i, ny));
  }
  for (int j = ny; j > 0; --j) {
    border.push_back(top(0, j));
  }
  for (int k = 0; k < perimeter; ++k) {
    const auto b = static_cast<Eigen::Index>(top_count + k);
    vertices.row(b) << vertices(border[static_cast<std::size_t>(k)], 0),
        vertices(border[static_cast<std::size_t>(k)], 1), 0.0;
  }
  const auto bottom_centre = static_cast<int>(top_count + perimeter);
  vertices.row(bottom_centre) << 0.0, 0.0, 0.0;

  Triangles faces(2 * nx * ny + 2 * perimeter + perimeter, 3);
  Eigen::Index f = 0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      // Alternate the diagonal so the grid has no preferred direction.
      if ((i + j) % 2 == 0) {
        faces.row(f++) << top(i, j), top(i + 1, j), top(i + 1, j + 1);
        faces.row(f++) << top(i, j), top(i + 1, j + 1), top(i, j + 1);
      } else {
        faces.row(f++) << top(i, j), top(i + 1, j), top(i, j + 1);
        faces.row(f++) << top(i + 1, j), top(i + 1, j + 1), top(i, j + 1);
      }
    }
  }
  for (int k = 0; k < perimeter; ++k) {
    const int k1 = (k + 1) % perimeter;
    const int a = border[static_cast<std::size_t>(k)];
    const int b = border[static_cast<std::size_t>(k1)];
    const auto a0 = static_cast<int>(top_count + k);
    const auto b0 = static_cast<int>(top_count + k1);
    faces.row(f++) << a, a0, b0;
    faces.row(f++) << a, b0, b;
    faces.row(f++) << bottom_centre, b0, a0;
  }
  return place_mold(std::move(vertices), std::move(faces), MoldLoadOptions{}, machine, name);
}

}  // namespace

Mold make_truncated_cone(double height_mm, double top_radius_mm, double bottom_radius_mm, int segments,
                         const MachineProfile& machine)
{
  require_positive(height_mm, "height_mm");
  require_positive(top_radius_mm, "top_radius_mm");
  require_positive(bottom_radius_mm, "bottom_radius_mm");
  if (segments < 3) {
    throw std::invalid_argument(fmt::format("segments must be >= 3, got {}", segments));
  }
  Positions3 vertices(2 * segments + 2, 3);
  const int top_centre = 2 * segments;
  const int bottom_centre = 2 * segments + 1;
  for (int i = 0; i < segments; ++i) {
    const double angle = 2.0 * std::numbers::pi * i / segments;
    vertices.row(i) << top_radius_mm * std::cos(angle), top_radius_mm * std::sin(angle), height_mm;
    vertices.row(segments + i) << bottom_radius_mm * std::cos(angle), bottom_radius_mm * std::sin(angle), 0.0;
  }
  vertices.row(top_centre) << 0.0, 0.0, height_mm;
  vertices.row(bottom_centre) << 0.0, 0.0, 0.0;
  Triangles faces(4 * segments, 3);
  for (int i = 0; i < segments; ++i) {
    const int j = (i + 1) % segments;
    faces.row(4 * i + 0) << top_centre, i, j;
    faces.row(4 * i + 1) << segments + i, segments + j, j;
    faces.row(4 * i + 2) << segments + i, j, i;
    faces.row(4 * i + 3) << bottom_centre, segments + j, segments + i;
  }
  return place_mold(std::move(vertices), std::move(faces), MoldLoadOptions{}, machine,
                    fmt::format("truncated cone h={:g} r_top={:g} r_bottom={:g}", height_mm, top_radius_mm,
                                bottom_radius_mm));
}

Mold make_block_with_dents(double size_x_mm, double size_y_mm, double height_mm, std::vector<Dent> dents,
                           const MachineProfile& machine, double top_edge_mm)
{
  require_positive(size_x_mm, "size_x_mm");
  require_positive(size_y_mm, "size_y_mm");
  require_positive(height_mm, "height_mm");
  require_positive(top_edge_mm, "top_edge_mm");
  double spacing = top_edge_mm;
  double total_depth = 0.0;
  for (const auto& dent : dents) {
    require_positive(dent.radius_mm, "dent radius_mm");
    require_positive(dent.depth_mm, "dent depth_mm");
    if (dent.depth_mm > dent.radius_mm) {
      throw std::invalid_argument(fmt::format("dent depth {} mm is more than its radius {} mm (not a cap)",
                                              dent.depth_mm, dent.radius_mm));
    }
    spacing = std::min(spacing, dent.radius_mm / 6.0);
    total_depth += dent.depth_mm;
  }
  if (total_depth >= height_mm) {
    throw std::invalid_argument(
        fmt::format("dents up to {} mm deep do not fit a block {} mm high", total_depth, height_mm));
  }
  auto relief = [&dents](double x, double y) {
    double depth = 0.0;
    for (const auto& dent : dents) {
      depth += cap_height(std::hypot(x - dent.x_mm, y - dent.y_mm), dent.radius_mm, dent.depth_mm);
    }
    return -depth;
  };
  return make_height_field_block(
      size_x_mm, size_y_mm, height_mm, spacing, relief, machine,
      fmt::format("block {:g}x{:g}x{:g} with {} dents", size_x_mm, size_y_mm, height_mm, dents.size()));
}

Mold make_bump_field(double size_x_mm, double size_y_mm, double height_mm, double bump_pitch_mm,
                     double bump_radius_mm, double bump_height_mm, const MachineProfile& machine)
{
  require_positive(size_x_mm, "size_x_mm");
  require_positive(size_y_mm, "size_y_mm");
  require_positive(height_mm, "height_mm");
  require_positive(bump_pitch_mm, "bump_pitch_mm");
  require_positive(bump_radius_mm, "bump_radius_mm");
  require_positive(bump_height_mm, "bump_height_mm");
  if (2.0 * bump_radius_mm > bump_pitch_mm || bump_height_mm > bump_radius_mm) {
    throw std::invalid_argument("bumps must not overlap (2 radius <= pitch) and be caps (height <= radius)");
  }
  const int count_x = static_cast<int>(std::floor(size_x_mm / bump_pitch_mm));
  const int count_y = static_cast<int>(std::floor(size_y_mm / bump_pitch_mm));
  auto relief = [=](double x, double y) {
    // The nearest bump centre of the grid centred on the block.
    const double gx = std::clamp(std::round((x / bump_pitch_mm) + 0.5 * (count_x - 1)), 0.0, count_x - 1.0);
    const double gy = std::clamp(std::round((y / bump_pitch_mm) + 0.5 * (count_y - 1)), 0.0, count_y - 1.0);
    const double cx = (gx - 0.5 * (count_x - 1)) * bump_pitch_mm;
    const double cy = (gy - 0.5 * (count_y - 1)) * bump_pitch_mm;
    return cap_height(std::hypot(x - cx, y - cy), bump_radius_mm, bump_height_mm);
  };
  return make_height_field_block(
      size_x_mm, size_y_mm, height_mm, std::min(0.5, bump_radius_mm / 4.0), relief, machine,
      fmt::format("bump field {:g}x{:g}x{:g} pitch {:g}", size_x_mm, size_y_mm, height_mm, bump_pitch_mm));
}

double bump_field_cell_air_mm3(double bump_pitch_mm, double bump_radius_mm, double bump_height_mm)
{
  const double cap_volume = std::numbers::pi * bump_height_mm *
                            (3.0 * bump_radius_mm * bump_radius_mm + bump_height_mm * bump_height_mm) / 6.0;
  return bump_pitch_mm * bump_pitch_mm * bump_height_mm - cap_volume;
}

}  // namespace thermoform::sim
