// The kit's plan: footprint, drains, pins, then the parts (booleans in kit_solids.cpp).
#include "kit/kit.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "thermoform/sim/errors.hpp"

#include "mesh/mold_loader.hpp"

namespace thermoform::sim {
namespace {

constexpr double kOnBedMm = 0.01;          // a face this close to the lowest z rests on the bed
constexpr double kMinFlatAreaMm2 = 1.0;    // less than this on the bed: the bottom is not flat
constexpr double kLowestBandMm = 1.0;      // the fallback outline: the convex hull of the lowest 1 mm
constexpr double kWallMm = 1.0;            // printed wall left between two features
constexpr double kOverlapMm = 0.5;         // a pin reaches this far into the spacer it is fused to
constexpr double kPlateCornerCutMm = 5.0;  // the plate's orientation mark

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b)
{
  return a.x() * b.y() - a.y() * b.x();
}

double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b)
{
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> points)
{
  std::sort(points.begin(), points.end(),
            [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  if (points.size() < 3) {
    return points;
  }
  std::vector<Eigen::Vector2d> hull(2 * points.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && cross2(hull[k - 1] - hull[k - 2], points[i] - hull[k - 2]) <= 0) {
      --k;
    }
    hull[k++] = points[i];
  }
  for (std::size_t i = points.size() - 1, lower = k + 1; i > 0; --i) {
    while (k >= lower && cross2(hull[k - 1] - hull[k - 2], points[i - 1] - hull[k - 2]) <= 0) {
      --k;
    }
    hull[k++] = points[i - 1];
  }
  hull.resize(k - 1);
  return hull;  // counter-clockwise
}

double region_area(const PlanarRegion& region)
{
  double area = 0.0;
  for (Eigen::Index t = 0; t < region.triangles.rows(); ++t) {
    const Eigen::Vector2d a = region.vertices.row(region.triangles(t, 0)).transpose();
    const Eigen::Vector2d b = region.vertices.row(region.triangles(t, 1)).transpose();
    const Eigen::Vector2d c = region.vertices.row(region.triangles(t, 2)).transpose();
    area += 0.5 * cross2(b - a, c - a);
  }
  return area;
}

std::vector<std::pair<int, int>> boundary_edges(const PlanarRegion& region)
{
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index t = 0; t < region.triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      ++directed[{region.triangles(t, k), region.triangles(t, (k + 1) % 3)}];
    }
  }
  std::vector<std::pair<int, int>> edges;
  for (const auto& [edge, count] : directed) {
    if (directed.find({edge.second, edge.first}) == directed.end()) {
      edges.push_back(edge);
    }
  }
  return edges;
}

/// The z values where the vertical line through p crosses the mold's surface, sorted.
std::vector<double> vertical_crossings(const Mold& mold, const Eigen::Vector2d& p)
{
  std::vector<double> z;
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(f, 0)).transpose();
    const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(f, 1)).transpose();
    const Eigen::Vector3d c = mold.vertices_mm.row(mold.faces(f, 2)).transpose();
    const Eigen::Vector2d a2 = a.head<2>(), b2 = b.head<2>(), c2 = c.head<2>();
    const double area = cross2(b2 - a2, c2 - a2);
    if (std::abs(area) < 1e-12) {
      continue;  // vertical face
    }
    const double u = cross2(b2 - p, c2 - p) / area;
    const double v = cross2(c2 - p, a2 - p) / area;
    const double w = 1.0 - u - v;
    if (u < 0.0 || v < 0.0 || w < 0.0) {
      continue;
    }
    z.push_back(u * a.z() + v * b.z() + w * c.z());
  }
  std::sort(z.begin(), z.end());
  // A line through an edge or a vertex meets every face around it at the same height: once.
  z.erase(std::unique(z.begin(), z.end(), [](double a, double b) { return b - a < 1e-9; }), z.end());
  return z;
}

}  // namespace

Solid solid_of(const Mold& mold)
{
  return Solid{mold.vertices_mm, mold.faces};
}

Eigen::Vector2d kit_plate_size_mm(const MachineProfile& machine)
{
  return {machine.kit.container_x_mm - machine.kit.fit_clearance_mm,
          machine.kit.container_y_mm - machine.kit.fit_clearance_mm};
}

double kit_pin_diameter_mm(const MachineProfile& machine)
{
  return machine.plate_hole_diameter_mm - machine.kit.fit_clearance_mm;
}

bool region_contains(const PlanarRegion& region, const Eigen::Vector2d& p)
{
  for (Eigen::Index t = 0; t < region.triangles.rows(); ++t) {
    const Eigen::Vector2d a = region.vertices.row(region.triangles(t, 0)).transpose();
    const Eigen::Vector2d b = region.vertices.row(region.triangles(t, 1)).transpose();
    const Eigen::Vector2d c = region.vertices.row(region.triangles(t, 2)).transpose();
    if (cross2(b - a, p - a) >= 0.0 && cross2(c - b, p - b) >= 0.0 && cross2(a - c, p - c) >= 0.0) {
      return true;
    }
  }
  return false;
}

namespace {

double distance_to_edges(const PlanarRegion& region, const std::vector<std::pair<int, int>>& edges,
                         const Eigen::Vector2d& p)
{
  double d = std::numeric_limits<double>::infinity();
  for (const auto& [a, b] : edges) {
    d = std::min(d,
                 segment_distance(p, region.vertices.row(a).transpose(), region.vertices.row(b).transpose()));
  }
  return d;
}

}  // namespace

double distance_to_boundary(const PlanarRegion& region, const Eigen::Vector2d& p)
{
  return distance_to_edges(region, boundary_edges(region), p);
}

Footprint model_footprint(const Mold& mold, const std::string& name)
{
  Footprint footprint;
  const double z_min = mold.vertices_mm.col(2).minCoeff();
  std::map<int, int> index;
  std::vector<Eigen::Vector3i> triangles;
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    const Eigen::Vector3i corners = mold.faces.row(f).transpose();
    bool on_bed = true;
    for (int k = 0; k < 3; ++k) {
      on_bed = on_bed && mold.vertices_mm(corners[k], 2) <= z_min + kOnBedMm;
    }
    const Eigen::Vector3d a = mold.vertices_mm.row(corners[0]).transpose();
    const Eigen::Vector3d n = (mold.vertices_mm.row(corners[1]).transpose() - a)
                                  .cross(mold.vertices_mm.row(corners[2]).transpose() - a);
    if (!on_bed || !(n.z() < 0.0)) {
      continue;
    }
    Eigen::Vector3i t;
    for (int k = 0; k < 3; ++k) {
      t[k] = index.try_emplace(corners[k], static_cast<int>(index.size())).first->second;
    }
    triangles.emplace_back(t[0], t[2], t[1]);  // facing down; counter-clockwise seen from above
  }
  footprint.region.vertices.resize(static_cast<Eigen::Index>(index.size()), 2);
  for (const auto& [vertex, row] : index) {
    footprint.region.vertices.row(row) = mold.vertices_mm.row(vertex).head<2>();
  }
  footprint.region.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    footprint.region.triangles.row(static_cast<Eigen::Index>(i)) = triangles[i].transpose();
  }
  footprint.area_mm2 = region_area(footprint.region);
  if (footprint.area_mm2 < kMinFlatAreaMm2) {
    // The model below z_min + band: its vertices there and where its edges cross that height.
    const double z_cut = z_min + kLowestBandMm;
    std::vector<Eigen::Vector2d> lowest;
    for (Eigen::Index v = 0; v < mold.vertices_mm.rows(); ++v) {
      if (mold.vertices_mm(v, 2) <= z_cut) {
        lowest.emplace_back(mold.vertices_mm(v, 0), mold.vertices_mm(v, 1));
      }
    }
    for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(f, k)).transpose();
        const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(f, (k + 1) % 3)).transpose();
        if ((a.z() - z_cut) * (b.z() - z_cut) < 0.0) {
          const double t = (z_cut - a.z()) / (b.z() - a.z());
          lowest.emplace_back((a + t * (b - a)).head<2>());
        }
      }
    }
    const std::vector<Eigen::Vector2d> hull = convex_hull(lowest);
    PlanarRegion fan;
    fan.vertices.resize(static_cast<Eigen::Index>(hull.size()), 2);
    for (std::size_t i = 0; i < hull.size(); ++i) {
      fan.vertices.row(static_cast<Eigen::Index>(i)) = hull[i].transpose();
    }
    fan.triangles.resize(std::max<Eigen::Index>(0, static_cast<Eigen::Index>(hull.size()) - 2), 3);
    for (Eigen::Index i = 0; i < fan.triangles.rows(); ++i) {
      fan.triangles.row(i) << 0, static_cast<int>(i + 1), static_cast<int>(i + 2);
    }
    const double flat_area = footprint.area_mm2;
    footprint.region = fan;
    footprint.area_mm2 = region_area(fan);
    footprint.flat = false;
    footprint.note = fmt::format(
        "{}: the bottom is not flat ({:.2f} mm^2 rest on the bed); the spacer is extruded from the convex "
        "outline of the lowest {:g} mm ({:.0f} mm^2) and the model touches it only there",
        name, flat_area, kLowestBandMm, footprint.area_mm2);
  }
  // The diameter over the outline's convex hull (its farthest points are hull vertices).
  std::vector<Eigen::Vector2d> points;
  for (Eigen::Index v = 0; v < footprint.region.vertices.rows(); ++v) {
    points.emplace_back(footprint.region.vertices.row(v).transpose());
  }
  const std::vector<Eigen::Vector2d> hull = convex_hull(points);
  for (std::size_t i = 0; i < hull.size(); ++i) {
    for (std::size_t j = i + 1; j < hull.size(); ++j) {
      footprint.diameter_mm = std::max(footprint.diameter_mm, (hull[i] - hull[j]).norm());
    }
  }
  return footprint;
}

std::vector<PlateHole> plate_holes(const MachineProfile& machine)
{
  const double pitch = machine.plate_hole_pitch_mm;
  const int nx = static_cast<int>(std::floor(machine.working_area_x_mm / 2.0 / pitch));
  const int ny = static_cast<int>(std::floor(machine.working_area_y_mm / 2.0 / pitch));
  std::vector<PlateHole> holes;
  for (int j = -ny; j <= ny; ++j) {
    for (int i = -nx; i <= nx; ++i) {
      holes.push_back({i, j, Eigen::Vector2d(i * pitch, j * pitch)});
    }
  }
  return holes;
}

Solid make_kit_plate(const MachineProfile& machine)
{
  const Eigen::Vector2d half = kit_plate_size_mm(machine) / 2.0;
  const double r = machine.plate_hole_diameter_mm / 2.0;
  std::vector<Polygon2> holes;
  for (const PlateHole& hole : plate_holes(machine)) {
    if (std::abs(hole.centre_mm.x()) + r + kWallMm > half.x() ||
        std::abs(hole.centre_mm.y()) + r + kWallMm > half.y()) {
      throw InputError(fmt::format(
          "{}: the plate ({:g} x {:g} mm, kit.container_* minus kit.fit_clearance_mm) cannot hold the hole "
          "at "
          "({:g}, {:g}) mm with {:g} mm of wall",
          machine.name, 2 * half.x(), 2 * half.y(), hole.centre_mm.x(), hole.centre_mm.y(), kWallMm));
    }
    const Solid disc = vertical_cylinder(hole.centre_mm, r, 0.0, 1.0, true);
    Polygon2 polygon;
    for (int k = 0; k < 24; ++k) {
      polygon.emplace_back(disc.vertices(k, 0), disc.vertices(k, 1));
    }
    holes.push_back(polygon);
  }
  // The grid is symmetric, so the plate could go in turned; the corner cut at +x +y (the machine's back
  // right) says which way it goes and where hole (0, 0) is counted from.
  const Polygon2 outer = {{-half.x(), -half.y()},
                          {half.x(), -half.y()},
                          {half.x(), half.y() - kPlateCornerCutMm},
                          {half.x() - kPlateCornerCutMm, half.y()},
                          {-half.x(), half.y()}};
  const double top = -machine.kit.spacer_height_mm;
  return extrude(triangulate_with_holes(outer, holes), top - machine.kit.plate_thickness_mm, top);
}

Kit build_kit(const Mold& model, const Mold& vented, const std::vector<Vent>& vents,
              const MachineProfile& machine, const std::string& name)
{
  Kit kit;
  const KitProfile& p = machine.kit;
  const double spacer = p.spacer_height_mm;
  const double pin_r = kit_pin_diameter_mm(machine) / 2.0;
  const double hole_r = machine.plate_hole_diameter_mm / 2.0;  // the model's holes too: pin + clearance
  const double hole_depth = p.pin_length_mm + p.fit_clearance_mm;
  const double groove_w = machine.vent_channel_mm;
  const double groove_depth = machine.vent_channel_mm;

  const double z_min = model.vertices_mm.col(2).minCoeff();
  if (std::abs(z_min) > kOnBedMm) {
    throw InputError(
        fmt::format("{}: the model does not reach the bed (its lowest point is at z = {:.2f} mm); the "
                    "spacer's top is z = 0",
                    name, z_min));
  }
  kit.footprint = model_footprint(model, name);
  const Footprint& fp = kit.footprint;
  const std::vector<std::pair<int, int>> outline = boundary_edges(fp.region);  // once, not per query
  auto inside_by = [&](const Eigen::Vector2d& q, double margin) {
    return region_contains(fp.region, q) && distance_to_edges(fp.region, outline, q) >= margin;
  };
  if (!fp.note.empty()) {
    kit.warnings.push_back(fp.note);
  }
  const Eigen::Vector2d plate_half = kit_plate_size_mm(machine) / 2.0;
  const Eigen::Vector2d lo = fp.region.vertices.colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = fp.region.vertices.colwise().maxCoeff().transpose();
  if (lo.x() < -plate_half.x() || lo.y() < -plate_half.y() || hi.x() > plate_half.x() ||
      hi.y() > plate_half.y()) {
    throw InputError(fmt::format(
        "{}: the footprint ({:.1f}..{:.1f} x {:.1f}..{:.1f} mm) is larger than the container's plate "
        "({:g} x {:g} mm)",
        name, lo.x(), hi.x(), lo.y(), hi.y(), 2 * plate_half.x(), 2 * plate_half.y()));
  }
  kit.plate = make_kit_plate(machine);
  const std::vector<PlateHole> holes = plate_holes(machine);

  // Drains first: the pins then keep clear of every channel, groove and drain hole.
  std::vector<Solid> spacer_cuts;
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> grooves;
  std::vector<Eigen::Vector2d> exits;
  std::vector<Eigen::Vector2d> drain_holes;
  const double plate_bottom = -spacer - p.plate_thickness_mm;
  for (const Vent& vent : vents) {
    const Eigen::Vector3d wide_top =
        vent.position_mm - machine.vent_channel_depth_mm * vent.normal.normalized();
    const Eigen::Vector2d exit = wide_top.head<2>();
    KitVentDrain drain;
    drain.pocket_id = vent.pocket_id;
    drain.exit_mm = exit;
    VentPath path{vent.pocket_id,
                  {vent.position_mm + 0.5 * vent.normal.normalized(), wide_top,
                   Eigen::Vector3d(exit.x(), exit.y(), 0.0)}};
    exits.push_back(exit);
    spacer_cuts.push_back(vertical_cylinder(exit, groove_w / 2.0, -spacer - 1.0, 1.0, true));
    if (!region_contains(fp.region, exit)) {
      drain.route = "beside_spacer";
      kit.summary.drains.push_back(drain);
      kit.vent_paths.push_back(path);
      continue;
    }
    std::vector<const PlateHole*> by_distance;
    for (const PlateHole& hole : holes) {
      by_distance.push_back(&hole);
    }
    std::sort(by_distance.begin(), by_distance.end(), [&](const PlateHole* a, const PlateHole* b) {
      return (a->centre_mm - exit).squaredNorm() < (b->centre_mm - exit).squaredNorm();
    });
    const PlateHole* chosen = nullptr;
    if ((by_distance.front()->centre_mm - exit).norm() <= hole_r - 0.3) {
      chosen = by_distance.front();
      drain.route = "over_hole";
    } else {
      for (const PlateHole* hole : by_distance) {
        const Eigen::Vector2d h = hole->centre_mm;
        bool ok = inside_by(h, groove_w / 2.0 + kWallMm);
        const int samples = std::max(2, static_cast<int>((h - exit).norm() / 0.5));
        for (int s = 0; ok && s <= samples; ++s) {
          const Eigen::Vector2d q = exit + (h - exit) * (static_cast<double>(s) / samples);
          ok = inside_by(q, groove_w / 2.0 + 0.5);
        }
        if (ok) {
          chosen = hole;
          drain.route = "groove";
          break;
        }
      }
    }
    if (chosen == nullptr) {
      drain.route = "blocked";
      kit.warnings.push_back(
          fmt::format("{}: the vent of air pocket {} exits the bottom at ({:.1f}, {:.1f}) mm with no plate "
                      "hole reachable "
                      "under the spacer; drill it through to the spacer's side by hand",
                      name, vent.pocket_id, exit.x(), exit.y()));
      kit.summary.drains.push_back(drain);
      kit.vent_paths.push_back(path);
      continue;
    }
    drain.hole_i = chosen->i;
    drain.hole_j = chosen->j;
    const Eigen::Vector2d h = chosen->centre_mm;
    drain_holes.push_back(h);
    if (drain.route == "groove") {
      drain.groove_length_mm = (h - exit).norm();
      grooves.emplace_back(exit, h);
      // Square ends half a width past the exit and the hole: over the hole the groove covers all of it,
      // and no face of it lies in a plane with another tool's (slivers that float rounding would fold).
      const Eigen::Vector2d along = (h - exit).normalized() * (groove_w / 2.0);
      spacer_cuts.push_back(
          horizontal_slot(exit - along, h + along, groove_w, -spacer - 1.0, -spacer + groove_depth));
      const double mid = -spacer + groove_depth / 2.0;
      path.points.emplace_back(exit.x(), exit.y(), mid);
      path.points.emplace_back(h.x(), h.y(), mid);
    } else {
      path.points.emplace_back(exit.x(), exit.y(), -spacer - 0.1);
    }
    path.points.emplace_back(h.x(), h.y(), -spacer - 0.1);
    path.points.emplace_back(h.x(), h.y(), plate_bottom - 0.5);
    kit.summary.drains.push_back(drain);
    kit.vent_paths.push_back(path);
  }

  // Pin candidates: plate hole centres inside the footprint with a wall around the model's pin hole,
  // clear of channels, grooves and drain holes, under solid model at least hole depth + wall high.
  const double keep_clear = groove_w / 2.0 + hole_r + kWallMm;
  std::vector<const PlateHole*> candidates;
  for (const PlateHole& hole : holes) {
    const Eigen::Vector2d h = hole.centre_mm;
    if (!inside_by(h, hole_r + kWallMm)) {
      continue;
    }
    bool clear = true;
    for (const Eigen::Vector2d& e : exits) {
      clear = clear && (h - e).norm() >= keep_clear;
    }
    for (const auto& [a, b] : grooves) {
      clear = clear && segment_distance(h, a, b) >= keep_clear;
    }
    for (const Eigen::Vector2d& d : drain_holes) {
      clear = clear && (h - d).norm() >= 2.0 * hole_r + kWallMm;
    }
    if (!clear) {
      continue;
    }
    const std::vector<double> z = vertical_crossings(vented, h);
    if (z.size() < 2 || z[0] > kOnBedMm || z[1] < hole_depth + kWallMm) {
      continue;
    }
    candidates.push_back(&hole);
  }
  if (candidates.size() < 2) {
    throw InputError(fmt::format(
        "{}: the footprint ({:.0f} mm^2, {:.1f} mm across) is too small for two pins: {} plate hole "
        "centre(s) "
        "lie {:g} mm inside it, clear of the vents, under {:g} mm of solid model",
        name, fp.area_mm2, fp.diameter_mm, candidates.size(), hole_r + kWallMm, hole_depth + kWallMm));
  }
  std::pair<const PlateHole*, const PlateHole*> best{nullptr, nullptr};
  double best_distance = -1.0;
  for (std::size_t a = 0; a < candidates.size(); ++a) {
    for (std::size_t b = a + 1; b < candidates.size(); ++b) {
      const double d = (candidates[a]->centre_mm - candidates[b]->centre_mm).norm();
      if (d > best_distance + 1e-9) {
        best_distance = d;
        best = {candidates[a], candidates[b]};
      }
    }
  }
  std::vector<Solid> pins;
  std::vector<Solid> model_holes;
  for (const PlateHole* hole : {best.first, best.second}) {
    const Eigen::Vector2d h = hole->centre_mm;
    KitPin pin;
    pin.hole_i = hole->i;
    pin.hole_j = hole->j;
    pin.machine_mm = Eigen::Vector3d(h.x(), h.y(), 0.0);
    pin.model = model.placement.to_model(pin.machine_mm);
    kit.summary.pins.push_back(pin);
    pins.push_back(vertical_cylinder(h, pin_r, -spacer - p.pin_length_mm, -spacer + kOverlapMm, false));
    pins.push_back(vertical_cylinder(h, pin_r, -kOverlapMm, p.pin_length_mm, false));
    model_holes.push_back(vertical_cylinder(h, hole_r, -1.0, hole_depth, true));
  }

  kit.spacer = boolean_kit_part(extrude(fp.region, -spacer, 0.0), spacer_cuts, pins,
                                fmt::format("{}: the spacer", name).c_str());
  const Solid holed =
      boolean_kit_part(solid_of(vented), model_holes, {}, fmt::format("{}: the pin holes", name).c_str());
  kit.model.vertices_mm = holed.vertices;
  kit.model.faces = holed.faces;
  kit.model.placement = vented.placement;
  kit.model.source_path = vented.source_path;

  KitSummary& s = kit.summary;
  s.written = true;
  s.spacer_height_mm = spacer;
  s.plate_thickness_mm = p.plate_thickness_mm;
  s.plate_x_mm = 2.0 * plate_half.x();
  s.plate_y_mm = 2.0 * plate_half.y();
  s.pin_diameter_mm = 2.0 * pin_r;
  s.pin_length_mm = p.pin_length_mm;
  s.plate_hole_diameter_mm = machine.plate_hole_diameter_mm;
  s.model_hole_diameter_mm = 2.0 * hole_r;
  s.model_hole_depth_mm = hole_depth;
  s.fit_clearance_mm = p.fit_clearance_mm;
  s.footprint_area_mm2 = fp.area_mm2;
  s.footprint_diameter_mm = fp.diameter_mm;
  s.footprint_flat = fp.flat;
  s.pin_distance_mm = best_distance;
  return kit;
}

void write_kit_plate_stl(const MachineProfile& machine, const std::filesystem::path& path)
{
  Mold plate;
  const Solid solid = make_kit_plate(machine);
  plate.vertices_mm = solid.vertices;
  plate.faces = solid.faces;
  write_stl(plate, path, false);
}

}  // namespace thermoform::sim
