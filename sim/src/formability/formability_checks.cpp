// The geometric formability rules (docs/formability.md). The pull direction is +z: the sheet comes
// down from above, so a face is formable when it faces up with enough draft and nothing of the mold
// lies above it. Overhangs need no ray: on a closed mold the solid itself is above a downward face.
// Upward faces hidden under an overhang are found with vertical rays through a 2D grid of the mold's
// faces (no CGAL: a vertical ray against a triangle is a point-in-triangle test in x-y).

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>
#include <string_view>
#include <utility>

#include "thermoform/sim/formability.hpp"

#include "formability/face_rules.hpp"

namespace thermoform::sim {

using formability::edge_connected_regions;
using formability::FaceGeometry;
using formability::FaceRule;
using formability::FaceRules;
using formability::format_position;
using formability::sort_findings;

namespace {

/// Regions smaller than this are notes, not warnings: tessellation slivers rather than a feature.
constexpr double min_warning_area_mm2 = 1.0;

/// Faces bucketed by their x-y bounding box on a uniform grid, for vertical rays.
class VerticalRayGrid {
 public:
  VerticalRayGrid(const Mold& mold, const std::vector<FaceGeometry>& faces) : mold_(mold)
  {
    const Eigen::Vector2d low = mold.vertices_mm.leftCols<2>().colwise().minCoeff().transpose();
    const Eigen::Vector2d high = mold.vertices_mm.leftCols<2>().colwise().maxCoeff().transpose();
    low_ = low;
    const Eigen::Vector2d size = (high - low).cwiseMax(1e-9);
    // About one face per cell on average.
    const double cell = std::sqrt(size.prod() / std::max<double>(1.0, static_cast<double>(faces.size())));
    nx_ = std::clamp(static_cast<int>(size.x() / cell) + 1, 1, 4096);
    ny_ = std::clamp(static_cast<int>(size.y() / cell) + 1, 1, 4096);
    cell_ = Eigen::Vector2d(size.x() / nx_, size.y() / ny_);
    start_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
    // Two passes (count, fill) over faces that are not vertical: a vertical face is hit edge-on only.
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<int> fill;
      if (pass == 1) {
        std::partial_sum(start_.begin(), start_.end(), start_.begin());
        entries_.resize(static_cast<std::size_t>(start_.back()));
        fill.assign(start_.begin(), start_.end() - 1);
      }
      for (std::size_t f = 0; f < faces.size(); ++f) {
        if (std::abs(faces[f].normal.z()) < 1e-12 || faces[f].area_mm2 <= 0.0) {
          continue;
        }
        const auto [i0, j0, i1, j1] = cell_range(static_cast<int>(f));
        for (int j = j0; j <= j1; ++j) {
          for (int i = i0; i <= i1; ++i) {
            const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
            if (pass == 0) {
              ++start_[c + 1];
            } else {
              entries_[static_cast<std::size_t>(fill[c]++)] = static_cast<int>(f);
            }
          }
        }
      }
    }
  }

  /// The lowest height above `z_mm` at which the mold crosses the vertical line through (x, y), or
  /// infinity. `skip_face` is the face the ray starts on.
  [[nodiscard]] double lowest_hit_above(double x, double y, double z_mm, int skip_face) const
  {
    const int i = std::clamp(static_cast<int>((x - low_.x()) / cell_.x()), 0, nx_ - 1);
    const int j = std::clamp(static_cast<int>((y - low_.y()) / cell_.y()), 0, ny_ - 1);
    const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
    double best = std::numeric_limits<double>::infinity();
    for (int e = start_[c]; e < start_[c + 1]; ++e) {
      const int f = entries_[static_cast<std::size_t>(e)];
      if (f == skip_face) {
        continue;
      }
      const std::optional<double> hit = height_on_face(f, x, y, 0.0);
      if (!hit) {
        continue;
      }
      const double z = *hit;
      if (z > z_mm && z < best) {
        best = z;
      }
    }
    return best;
  }

  /// The highest point of the mold on the vertical line through (x, y), or 0 (the bed) where the line
  /// misses it. Corners count as inside, so a line through a shared edge does not fall between faces.
  [[nodiscard]] double top_height(double x, double y) const
  {
    const int i = std::clamp(static_cast<int>((x - low_.x()) / cell_.x()), 0, nx_ - 1);
    const int j = std::clamp(static_cast<int>((y - low_.y()) / cell_.y()), 0, ny_ - 1);
    const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
    double best = 0.0;
    for (int e = start_[c]; e < start_[c + 1]; ++e) {
      const int f = entries_[static_cast<std::size_t>(e)];
      // Corners count as inside, so a line through a shared edge does not fall between faces.
      best = std::max(best, height_on_face(f, x, y, 1e-9).value_or(0.0));
    }
    return best;
  }

 private:
  /// Height of face `f` on the vertical line through (x, y), or nothing where the line misses it (by more
  /// than `slack` in barycentric coordinates) or the face is vertical.
  [[nodiscard]] std::optional<double> height_on_face(int f, double x, double y, double slack) const
  {
    const Eigen::Vector3d a = mold_.vertices_mm.row(mold_.faces(f, 0)).transpose();
    const Eigen::Vector3d b = mold_.vertices_mm.row(mold_.faces(f, 1)).transpose();
    const Eigen::Vector3d c = mold_.vertices_mm.row(mold_.faces(f, 2)).transpose();
    const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (det == 0.0) {
      return std::nullopt;
    }
    const double u = ((x - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (y - a.y())) / det;
    const double v = ((b.x() - a.x()) * (y - a.y()) - (x - a.x()) * (b.y() - a.y())) / det;
    if (u < -slack || v < -slack || u + v > 1.0 + slack) {
      return std::nullopt;
    }
    return a.z() + u * (b.z() - a.z()) + v * (c.z() - a.z());
  }

  std::array<int, 4> cell_range(int f) const
  {
    double x0 = std::numeric_limits<double>::infinity();
    double y0 = x0;
    double x1 = -x0;
    double y1 = -x0;
    for (int k = 0; k < 3; ++k) {
      const auto p = mold_.vertices_mm.row(mold_.faces(f, k));
      x0 = std::min(x0, p.x());
      x1 = std::max(x1, p.x());
      y0 = std::min(y0, p.y());
      y1 = std::max(y1, p.y());
    }
    auto ci = [&](double x) { return std::clamp(static_cast<int>((x - low_.x()) / cell_.x()), 0, nx_ - 1); };
    auto cj = [&](double y) { return std::clamp(static_cast<int>((y - low_.y()) / cell_.y()), 0, ny_ - 1); };
    return {ci(x0), cj(y0), ci(x1), cj(y1)};
  }

  const Mold& mold_;
  Eigen::Vector2d low_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d cell_ = Eigen::Vector2d::Ones();
  int nx_ = 1;
  int ny_ = 1;
  std::vector<int> start_;
  std::vector<int> entries_;
};

void add_fit_findings(const Mold& mold, const MachineProfile& machine, std::vector<FormabilityFinding>& out)
{
  const Eigen::Vector3d low = mold.vertices_mm.colwise().minCoeff().transpose();
  const Eigen::Vector3d high = mold.vertices_mm.colwise().maxCoeff().transpose();
  const Eigen::Vector3d size = high - low;
  const std::string machine_label =
      machine.name.empty() ? std::string() : fmt::format(" of machine {}", machine.name);
  const std::array<double, 2> area = {machine.working_area_x_mm, machine.working_area_y_mm};
  auto finding = [&](std::string kind, FindingSeverity severity, const Eigen::Vector3d& at_mm) {
    FormabilityFinding f;
    f.kind = std::move(kind);
    f.severity = severity;
    f.position_mm = at_mm;
    f.position_model = mold.placement.to_model(at_mm);
    f.unit = "mm";
    return f;
  };
  if (size.x() > area[0] || size.y() > area[1]) {
    const int axis = size.x() - area[0] >= size.y() - area[1] ? 0 : 1;
    Eigen::Vector3d at = Eigen::Vector3d::Zero();
    at[axis] = high[axis];
    FormabilityFinding f = finding("working_area", FindingSeverity::error, at);
    f.measured = size[axis];
    f.threshold = area[static_cast<std::size_t>(axis)];
    f.rule = fmt::format("footprint <= working area {:g} x {:g} mm", area[0], area[1]);
    f.message = fmt::format(
        "{}: footprint {:.1f} x {:.1f} mm is larger than the working area {:g} x {:g} mm{} (use --units or "
        "--fit-mm)",
        mold.source_path, size.x(), size.y(), area[0], area[1], machine_label);
    out.push_back(std::move(f));
  } else {
    const double margin_x = (area[0] - size.x()) / 2.0;
    const double margin_y = (area[1] - size.y()) / 2.0;
    const double wanted = machine.formability.clamp_margin_mm;
    if (std::min(margin_x, margin_y) < wanted) {
      const int axis = margin_x <= margin_y ? 0 : 1;
      Eigen::Vector3d at = Eigen::Vector3d::Zero();
      at[axis] = high[axis];
      FormabilityFinding f = finding("clamp_margin", FindingSeverity::warning, at);
      f.measured = std::min(margin_x, margin_y);
      f.threshold = wanted;
      f.rule = fmt::format("free sheet between footprint and clamp frame >= {:g} mm", wanted);
      f.message = fmt::format(
          "{}: only {:.1f} mm between the footprint and the clamp frame along {} (rule: >= {:g} mm)",
          mold.source_path, f.measured, axis == 0 ? 'x' : 'y', wanted);
      out.push_back(std::move(f));
    }
  }
  if (size.z() > machine.max_draw_depth_mm) {
    FormabilityFinding f = finding("draw_depth", FindingSeverity::error, Eigen::Vector3d(0.0, 0.0, high.z()));
    f.measured = size.z();
    f.threshold = machine.max_draw_depth_mm;
    f.rule = fmt::format("height <= maximum draw depth {:g} mm", machine.max_draw_depth_mm);
    f.message =
        fmt::format("{}: height {:.1f} mm exceeds the maximum draw depth {:g} mm{} (use --units or --fit-mm)",
                    mold.source_path, size.z(), machine.max_draw_depth_mm, machine_label);
    out.push_back(std::move(f));
  }
}

/// Gaps narrower than they are deep, seen from above: the mold's top height sampled on a grid, and along
/// every row and column the "trapped" depth of each sample below the lower of the highest points on
/// either side of it (the water a row would hold). A run of trapped samples is a gap of the run's width;
/// when its deepest point is deeper than the run is wide, the sheet spanning it risks a web (between
/// posts) or tearing (a narrow well). Runs of one sample are left out: below the grid's resolution.
void add_gap_findings(const Mold& mold, const VerticalRayGrid& grid, std::vector<FormabilityFinding>& out)
{
  const Eigen::Vector2d low = mold.vertices_mm.leftCols<2>().colwise().minCoeff().transpose();
  const Eigen::Vector2d high = mold.vertices_mm.leftCols<2>().colwise().maxCoeff().transpose();
  const Eigen::Vector2d size = high - low;
  const double cell = std::max(0.25, std::max(size.x(), size.y()) / 400.0);
  const int nx = std::max(1, static_cast<int>(std::ceil(size.x() / cell)));
  const int ny = std::max(1, static_cast<int>(std::ceil(size.y() / cell)));
  // Off the half-cell centres by an odd fraction, so samples do not sit on a generated mold's grid lines.
  const double jitter = 0.0618 * cell;
  std::vector<double> height(static_cast<std::size_t>(nx) * ny);
  auto at = [&](int i, int j) -> std::size_t { return static_cast<std::size_t>(j) * nx + i; };
  auto x_of = [&](int i) { return low.x() + (i + 0.5) * cell + jitter; };
  auto y_of = [&](int j) { return low.y() + (j + 0.5) * cell + jitter; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      height[at(i, j)] = grid.top_height(x_of(i), y_of(j));
    }
  }
  const double tolerance =
      1e-3 * std::max(1.0, height.empty() ? 1.0 : *std::max_element(height.begin(), height.end()));
  // Per sample: the worst gap through it (depth over width), its width and depth.
  std::vector<double> ratio(height.size(), 0.0);
  std::vector<double> gap_width(height.size(), 0.0);
  std::vector<double> gap_depth(height.size(), 0.0);
  auto scan = [&](int count, const std::function<std::size_t(int)>& index) {
    std::vector<double> left(static_cast<std::size_t>(count));
    std::vector<double> right(static_cast<std::size_t>(count));
    double m = 0.0;
    for (int k = 0; k < count; ++k) {
      m = std::max(m, height[index(k)]);
      left[static_cast<std::size_t>(k)] = m;
    }
    m = 0.0;
    for (int k = count - 1; k >= 0; --k) {
      m = std::max(m, height[index(k)]);
      right[static_cast<std::size_t>(k)] = m;
    }
    for (int k = 0; k < count;) {
      auto trapped = [&](int q) {
        return std::min(left[static_cast<std::size_t>(q)], right[static_cast<std::size_t>(q)]) -
               height[index(q)];
      };
      if (trapped(k) <= tolerance) {
        ++k;
        continue;
      }
      int end = k;
      double depth = 0.0;
      while (end < count && trapped(end) > tolerance) {
        depth = std::max(depth, trapped(end));
        ++end;
      }
      const double width = (end - k) * cell;
      if (end - k >= 2 && depth > width) {
        for (int q = k; q < end; ++q) {
          const std::size_t c = index(q);
          if (depth / width > ratio[c]) {
            ratio[c] = depth / width;
            gap_width[c] = width;
            gap_depth[c] = depth;
          }
        }
      }
      k = end;
    }
  };
  for (int j = 0; j < ny; ++j) {
    scan(nx, [&](int k) { return at(k, j); });
  }
  for (int i = 0; i < nx; ++i) {
    scan(ny, [&](int k) { return at(i, k); });
  }
  // Flagged samples joined by 4-neighbourhood: one finding per gap.
  std::vector<char> seen(height.size(), 0);
  for (int j0 = 0; j0 < ny; ++j0) {
    for (int i0 = 0; i0 < nx; ++i0) {
      if (ratio[at(i0, j0)] <= 0.0 || seen[at(i0, j0)] != 0) {
        continue;
      }
      std::vector<std::pair<int, int>> stack = {{i0, j0}};
      seen[at(i0, j0)] = 1;
      std::size_t worst = at(i0, j0);
      std::pair<int, int> worst_ij = {i0, j0};
      int samples = 0;
      while (!stack.empty()) {
        const auto [i, j] = stack.back();
        stack.pop_back();
        ++samples;
        if (ratio[at(i, j)] > ratio[worst]) {
          worst = at(i, j);
          worst_ij = {i, j};
        }
        const std::pair<int, int> next[] = {{i - 1, j}, {i + 1, j}, {i, j - 1}, {i, j + 1}};
        for (const auto& [a, b] : next) {
          if (a >= 0 && b >= 0 && a < nx && b < ny && ratio[at(a, b)] > 0.0 && seen[at(a, b)] == 0) {
            seen[at(a, b)] = 1;
            stack.emplace_back(a, b);
          }
        }
      }
      FormabilityFinding f;
      f.kind = "narrow_gap";
      f.severity = FindingSeverity::warning;
      f.position_mm = Eigen::Vector3d(x_of(worst_ij.first), y_of(worst_ij.second), height[worst]);
      f.position_model = mold.placement.to_model(f.position_mm);
      f.measured = gap_width[worst];
      f.threshold = gap_depth[worst];
      f.unit = "mm";
      f.rule = "a gap between parts or features must be at least as wide as it is deep";
      f.area_mm2 = samples * cell * cell;
      f.message = fmt::format(
          "narrow_gap: {:.1f} mm wide and {:.1f} mm deep: web or thinning risk ({:.1f} mm2 seen from above, "
          "at "
          "model {})",
          f.measured, f.threshold, f.area_mm2, format_position(f.position_model));
      out.push_back(std::move(f));
    }
  }
}

}  // namespace

namespace formability {

namespace {

int find_root(std::vector<int>& parent, int f)
{
  while (parent[static_cast<std::size_t>(f)] != f) {
    parent[static_cast<std::size_t>(f)] =
        parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(f)])];
    f = parent[static_cast<std::size_t>(f)];
  }
  return f;
}

/// Geometric rules first (fit, then reach, then draft), then what the simulation shows (the sheet,
/// then the air, then the colour).
int kind_order(const std::string& kind)
{
  static const std::array<std::string_view, 12> order = {
      "working_area", "draw_depth", "clamp_margin",    "undercut",
      "shadowed",     "narrow_gap", "draft",           "thin_sheet",
      "web",          "unreached",  "unvented_pocket", "stretch_beyond_compensation"};
  const auto found = std::find(order.begin(), order.end(), kind);
  return static_cast<int>(found - order.begin());
}

}  // namespace

std::vector<int> edge_connected_regions(const Triangles& triangles, const std::vector<std::uint8_t>& label)
{
  const auto n = static_cast<int>(triangles.rows());
  std::vector<int> parent(static_cast<std::size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<std::pair<std::uint64_t, int>> edges;
  edges.reserve(static_cast<std::size_t>(3 * n));
  for (int f = 0; f < n; ++f) {
    if (label[static_cast<std::size_t>(f)] == 0) {
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint32_t>(triangles(f, k));
      const auto b = static_cast<std::uint32_t>(triangles(f, (k + 1) % 3));
      edges.emplace_back((static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b), f);
    }
  }
  std::sort(edges.begin(), edges.end());
  for (std::size_t e = 1; e < edges.size(); ++e) {
    const int f = edges[e - 1].second;
    const int g = edges[e].second;
    if (edges[e - 1].first == edges[e].first &&
        label[static_cast<std::size_t>(f)] == label[static_cast<std::size_t>(g)]) {
      parent[static_cast<std::size_t>(find_root(parent, f))] = find_root(parent, g);
    }
  }
  for (int f = 0; f < n; ++f) {
    parent[static_cast<std::size_t>(f)] = find_root(parent, f);
  }
  return parent;
}

std::string format_position(const Eigen::Vector3d& p)
{
  return fmt::format("({:.1f}, {:.1f}, {:.1f})", p.x(), p.y(), p.z());
}

void sort_findings(std::vector<FormabilityFinding>& findings)
{
  std::stable_sort(findings.begin(), findings.end(),
                   [](const FormabilityFinding& a, const FormabilityFinding& b) {
                     if (a.severity != b.severity) {
                       return a.severity < b.severity;
                     }
                     if (kind_order(a.kind) != kind_order(b.kind)) {
                       return kind_order(a.kind) < kind_order(b.kind);
                     }
                     return a.area_mm2 > b.area_mm2;
                   });
}

}  // namespace formability

namespace {

double bed_tolerance_of(const Mold& mold)
{
  const double scale =
      std::max(1.0, (mold.vertices_mm.colwise().maxCoeff() - mold.vertices_mm.colwise().minCoeff()).norm());
  return 1e-6 * scale;
}

std::vector<FaceGeometry> face_geometry(const Mold& mold)
{
  const auto n = static_cast<std::size_t>(mold.faces.rows());
  std::vector<FaceGeometry> faces(n);
  for (std::size_t f = 0; f < n; ++f) {
    const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(static_cast<Eigen::Index>(f), 0)).transpose();
    const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(static_cast<Eigen::Index>(f), 1)).transpose();
    const Eigen::Vector3d c = mold.vertices_mm.row(mold.faces(static_cast<Eigen::Index>(f), 2)).transpose();
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    faces[f].centroid = (a + b + c) / 3.0;
    faces[f].area_mm2 = 0.5 * cross.norm();
    if (faces[f].area_mm2 > 0.0) {
      faces[f].normal = cross.normalized();
    }
  }
  return faces;
}

/// classify_mold_faces() with the faces' geometry and ray grid made by the caller, who uses them again.
FaceRules classify_faces(const Mold& mold, const MachineProfile& machine, std::vector<FaceGeometry> faces,
                         const VerticalRayGrid& grid)
{
  const auto n = faces.size();
  const double bed_tolerance = bed_tolerance_of(mold);
  // A face counts as facing down only beyond rounding: a vertical wall's normal may have n_z = -1e-17.
  const double vertical_tolerance = 1e-9;
  const double min_draft = machine.formability.min_draft_deg;
  std::vector<FaceRule> rule(n, FaceRule::none);
  std::vector<double> measured(n, 0.0);
  for (std::size_t f = 0; f < n; ++f) {
    const FaceGeometry& face = faces[f];
    if (face.area_mm2 <= 0.0) {
      continue;
    }
    const Eigen::Index fi = static_cast<Eigen::Index>(f);
    const double top =
        std::max({mold.vertices_mm(mold.faces(fi, 0), 2), mold.vertices_mm(mold.faces(fi, 1), 2),
                  mold.vertices_mm(mold.faces(fi, 2), 2)});
    if (top <= bed_tolerance) {
      continue;  // on the bed: the sheet never goes there
    }
    const double draft_deg = std::asin(std::clamp(face.normal.z(), -1.0, 1.0)) * 180.0 / std::numbers::pi;
    if (face.normal.z() < -vertical_tolerance) {
      rule[f] = FaceRule::undercut;
      measured[f] = draft_deg;
      continue;
    }
    const Eigen::Vector3d start = face.centroid + bed_tolerance * face.normal;
    const double hit =
        grid.lowest_hit_above(start.x(), start.y(), start.z() + bed_tolerance, static_cast<int>(f));
    if (std::isfinite(hit)) {
      rule[f] = FaceRule::shadowed;
      measured[f] = hit - face.centroid.z();
    } else if (draft_deg < min_draft) {
      rule[f] = FaceRule::draft;
      measured[f] = draft_deg;
    }
  }

  return FaceRules{std::move(faces), std::move(rule), std::move(measured)};
}

}  // namespace

FaceRules formability::classify_mold_faces(const Mold& mold, const MachineProfile& machine)
{
  std::vector<FaceGeometry> faces = face_geometry(mold);
  const VerticalRayGrid grid(mold, faces);
  return classify_faces(mold, machine, std::move(faces), grid);
}

std::vector<FormabilityFinding> check_formability(const Mold& mold, const MachineProfile& machine)
{
  std::vector<FormabilityFinding> findings;
  add_fit_findings(mold, machine, findings);

  std::vector<FaceGeometry> geometry = face_geometry(mold);
  const VerticalRayGrid grid(mold, geometry);
  const FaceRules classified = classify_faces(mold, machine, std::move(geometry), grid);
  const std::vector<FaceGeometry>& faces = classified.faces;
  const std::vector<FaceRule>& rule = classified.rule;
  const std::vector<double>& measured = classified.measured;
  const auto n = faces.size();
  const double min_draft = machine.formability.min_draft_deg;
  add_gap_findings(mold, grid, findings);

  std::vector<std::uint8_t> label(n);
  std::transform(rule.begin(), rule.end(), label.begin(),
                 [](FaceRule r) { return static_cast<std::uint8_t>(r); });
  const std::vector<int> region = edge_connected_regions(mold.faces, label);
  struct Region {
    FaceRule rule = FaceRule::none;
    int faces = 0;
    double area_mm2 = 0.0;
    int worst_face = -1;
  };
  std::vector<Region> regions(n);
  for (std::size_t f = 0; f < n; ++f) {
    if (rule[f] == FaceRule::none) {
      continue;
    }
    Region& r = regions[static_cast<std::size_t>(region[f])];
    r.rule = rule[f];
    ++r.faces;
    r.area_mm2 += faces[f].area_mm2;
    // Worst: the steepest overhang or wall; for a hidden face the deepest under its cover.
    const bool worse =
        r.worst_face < 0 ||
        (rule[f] == FaceRule::shadowed ? measured[f] > measured[static_cast<std::size_t>(r.worst_face)]
                                       : measured[f] < measured[static_cast<std::size_t>(r.worst_face)]);
    if (worse) {
      r.worst_face = static_cast<int>(f);
    }
  }
  for (const Region& r : regions) {
    if (r.rule == FaceRule::none) {
      continue;
    }
    const auto w = static_cast<std::size_t>(r.worst_face);
    FormabilityFinding f;
    f.severity = r.area_mm2 >= min_warning_area_mm2 ? FindingSeverity::warning : FindingSeverity::note;
    f.position_mm = faces[w].centroid;
    f.position_model = mold.placement.to_model(f.position_mm);
    f.measured = measured[w];
    f.faces = r.faces;
    f.area_mm2 = r.area_mm2;
    const std::string where = fmt::format("{} faces, {:.1f} mm2, at model {}", r.faces, r.area_mm2,
                                          format_position(f.position_model));
    switch (r.rule) {
      case FaceRule::undercut:
        f.kind = "undercut";
        f.unit = "deg";
        f.threshold = 0.0;
        f.rule = "no face above the bed may face down (draft >= 0 deg along +z)";
        f.message = fmt::format("undercut: faces point {:.1f} deg below horizontal ({})", -f.measured, where);
        break;
      case FaceRule::shadowed:
        f.kind = "shadowed";
        f.unit = "mm";
        f.threshold = 0.0;
        f.rule = "every face must be reachable from above along +z (nothing of the mold above it)";
        f.message =
            fmt::format("shadowed: surface {:.1f} mm below an overhang cannot be reached from above ({})",
                        f.measured, where);
        break;
      case FaceRule::draft:
        f.kind = "draft";
        f.unit = "deg";
        f.threshold = min_draft;
        f.rule = fmt::format("walls need draft >= {:g} deg", min_draft);
        f.message = fmt::format("draft: wall with {:.1f} deg draft, below {:g} deg ({})", f.measured,
                                min_draft, where);
        break;
      case FaceRule::none:
        break;
    }
    findings.push_back(std::move(f));
  }
  sort_findings(findings);
  return findings;
}

const FormabilityFinding* first_error(const std::vector<FormabilityFinding>& findings)
{
  for (const FormabilityFinding& f : findings) {
    if (f.severity == FindingSeverity::error) {
      return &f;
    }
  }
  return nullptr;
}

}  // namespace thermoform::sim
