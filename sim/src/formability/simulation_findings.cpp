// The simulation's formability findings (docs/formability.md, "From the simulation"). Each rule labels
// sheet triangles (or mold faces), joins edge-adjacent labelled ones into regions and reports a region
// at its worst element, so one thin wall is one finding, not hundreds of triangles.

#include "formability/simulation_findings.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <unordered_map>

#include "distance/mold_distance.hpp"
#include "formability/face_rules.hpp"

namespace thermoform::sim {

namespace {

using formability::format_position;

/// A sheet folded onto itself covers half its area: below this A'/A the free sheet has gathered more
/// than a double layer, a web, not wrinkles that the vacuum can still flatten.
constexpr double web_area_ratio = 0.5;
/// Unreached surface below this is the mesh scale of the sheet (its triangles are about 2 mm^2): a note.
constexpr double unreached_warning_area_mm2 = 4.0;
/// Unreached patches smaller than this are left out: a facet's corner, not a feature.
constexpr double unreached_min_area_mm2 = 1.0;

Eigen::Vector3d formed_centroid(const FormedSheet& formed, Eigen::Index t)
{
  const auto& tri = formed.sheet.triangles;
  return (formed.positions_mm.row(tri(t, 0)) + formed.positions_mm.row(tri(t, 1)) +
          formed.positions_mm.row(tri(t, 2)))
             .transpose() /
         3.0;
}

double rest_area(const SheetMesh& sheet, Eigen::Index t)
{
  const Eigen::Vector2d a = sheet.rest_mm.row(sheet.triangles(t, 0)).transpose();
  const Eigen::Vector2d b = sheet.rest_mm.row(sheet.triangles(t, 1)).transpose();
  const Eigen::Vector2d c = sheet.rest_mm.row(sheet.triangles(t, 2)).transpose();
  return 0.5 * std::abs((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

/// One region of labelled elements: how many, their area and the worst one.
struct Region {
  int count = 0;
  double area_mm2 = 0.0;
  Eigen::Index worst = -1;
};

/// Regions of the labelled elements; `worse(a, b)` says element a is worse than b.
std::vector<Region> regions_of(const Triangles& triangles, const std::vector<std::uint8_t>& label,
                               const std::function<double(Eigen::Index)>& area,
                               const std::function<bool(Eigen::Index, Eigen::Index)>& worse)
{
  const std::vector<int> root = formability::edge_connected_regions(triangles, label);
  std::unordered_map<int, Region> by_root;
  for (Eigen::Index t = 0; t < triangles.rows(); ++t) {
    if (label[static_cast<std::size_t>(t)] == 0) {
      continue;
    }
    Region& r = by_root[root[static_cast<std::size_t>(t)]];
    ++r.count;
    r.area_mm2 += area(t);
    if (r.worst < 0 || worse(t, r.worst)) {
      r.worst = t;
    }
  }
  std::vector<Region> out;
  out.reserve(by_root.size());
  for (const auto& [root_face, region] : by_root) {
    out.push_back(region);
  }
  // Deterministic order whatever the hash map's: by the worst element.
  std::sort(out.begin(), out.end(), [](const Region& a, const Region& b) { return a.worst < b.worst; });
  return out;
}

FormabilityFinding at_sheet(const FormedResult& r, Eigen::Index triangle)
{
  FormabilityFinding f;
  f.position_mm = formed_centroid(r.formed, triangle);
  f.position_model = r.mold.placement.to_model(f.position_mm);
  return f;
}

void add_thin_sheet(const FormedResult& r, std::vector<FormabilityFinding>& out)
{
  const double h0 = r.material.thickness_mm;
  const double fraction = r.machine.formability.min_thickness_fraction;
  const double limit = fraction * h0;
  const FormedSheet& formed = r.formed;
  const auto n = formed.sheet.triangles.rows();
  std::vector<std::uint8_t> thin(static_cast<std::size_t>(n), 0);
  for (Eigen::Index t = 0; t < n; ++t) {
    thin[static_cast<std::size_t>(t)] = formed.thickness_mm[t] < limit ? 1 : 0;
  }
  const auto regions = regions_of(
      formed.sheet.triangles, thin,
      [&](Eigen::Index t) { return rest_area(formed.sheet, t) * formed.area_ratio[t]; },
      [&](Eigen::Index a, Eigen::Index b) { return formed.thickness_mm[a] < formed.thickness_mm[b]; });
  for (const Region& region : regions) {
    FormabilityFinding f = at_sheet(r, region.worst);
    f.kind = "thin_sheet";
    f.severity = FindingSeverity::warning;
    f.measured = formed.thickness_mm[region.worst];
    f.threshold = limit;
    f.unit = "mm";
    f.rule = fmt::format("formed sheet thickness >= {:g} h0 ({:g} mm)", fraction, limit);
    f.faces = region.count;
    f.area_mm2 = region.area_mm2;
    f.message = fmt::format(
        "thin_sheet: the sheet thins to {:.2f} mm ({:.0f} % of {:g} mm) over {:.1f} mm2 at model {}: "
        "tearing risk",
        f.measured, 100.0 * f.measured / h0, h0, f.area_mm2, format_position(f.position_model));
    out.push_back(std::move(f));
  }
}

void add_webs(const FormedResult& r, std::vector<FormabilityFinding>& out)
{
  const FormedSheet& formed = r.formed;
  const double h0 = r.material.thickness_mm;
  const auto n = formed.sheet.triangles.rows();
  std::vector<std::uint8_t> web(static_cast<std::size_t>(n), 0);
  for (Eigen::Index t = 0; t < n; ++t) {
    if (!(formed.area_ratio[t] < web_area_ratio)) {
      continue;
    }
    // Gathered sheet lying on the mold or the bed is pressed flat; standing free, it is a web.
    web[static_cast<std::size_t>(t)] =
        r.target.nearest(formed_centroid(formed, t)).signed_distance_mm > h0 ? 1 : 0;
  }
  const auto regions = regions_of(
      formed.sheet.triangles, web, [&](Eigen::Index t) { return rest_area(formed.sheet, t); },
      [&](Eigen::Index a, Eigen::Index b) { return formed.area_ratio[a] < formed.area_ratio[b]; });
  for (const Region& region : regions) {
    FormabilityFinding f = at_sheet(r, region.worst);
    f.kind = "web";
    f.severity = FindingSeverity::warning;
    f.measured = formed.area_ratio[region.worst];
    f.threshold = web_area_ratio;
    f.unit = "A'/A";
    f.rule = fmt::format("free sheet must not gather to A'/A < {:g} (folded onto itself)", web_area_ratio);
    f.faces = region.count;
    f.area_mm2 = region.area_mm2;
    f.message = fmt::format(
        "web: {:.1f} mm2 of sheet gathers to A'/A {:.2f} standing free at model {}: it folds into a web",
        f.area_mm2, f.measured, format_position(f.position_model));
    out.push_back(std::move(f));
  }
}

void add_unreached(const FormedResult& r, std::vector<FormabilityFinding>& out)
{
  const Mold& mold = r.mold;
  const double h0 = r.material.thickness_mm;
  // The attached sheet's mid-surface rests h0/2 off the mold; farther than 1.5 h0 it does not touch it.
  const double reach_mm = 1.5 * h0;
  // Where a wall meets the bed the sheet bends with a radius of about its thickness: the lowest 2 h0 of
  // every wall stay clear of it on any part.
  const double corner_mm = 2.0 * h0;
  Mold sheet_surface;
  sheet_surface.vertices_mm = r.formed.positions_mm;
  sheet_surface.faces = r.formed.sheet.triangles;
  const MoldDistance to_sheet(sheet_surface);
  const formability::FaceRules rules = formability::classify_mold_faces(mold, r.machine);
  const auto n = mold.faces.rows();
  const Eigen::Index model_faces = mold.closing_faces_begin >= 0 ? mold.closing_faces_begin : n;
  std::vector<std::uint8_t> unreached(static_cast<std::size_t>(n), 0);
  std::vector<double> gap(static_cast<std::size_t>(n), 0.0);
  for (Eigen::Index f = 0; f < model_faces; ++f) {
    const formability::FaceGeometry& face = rules.faces[static_cast<std::size_t>(f)];
    if (face.area_mm2 <= 0.0) {
      continue;
    }
    // The centroid and a point halfway to each corner: a large facet is judged by more than its middle.
    int counted = 0;
    int far = 0;
    double worst = 0.0;
    for (int k = -1; k < 3; ++k) {
      const Eigen::Vector3d p =
          k < 0 ? face.centroid
                : Eigen::Vector3d(0.5 * (face.centroid + mold.vertices_mm.row(mold.faces(f, k)).transpose()));
      if (p.z() < corner_mm) {
        continue;
      }
      ++counted;
      const double d = std::abs(to_sheet.nearest_on_mold(p).signed_distance_mm);
      worst = std::max(worst, d);
      far += d > reach_mm ? 1 : 0;
    }
    if (counted > 0 && 2 * far >= counted + 1) {
      // Label by why: the sheet cannot reach a face it cannot see from above; otherwise it spans over it.
      const formability::FaceRule rule = rules.rule[static_cast<std::size_t>(f)];
      const bool hidden = rule == formability::FaceRule::undercut || rule == formability::FaceRule::shadowed;
      unreached[static_cast<std::size_t>(f)] = hidden ? 2 : 1;
      gap[static_cast<std::size_t>(f)] = worst;
    }
  }
  const auto regions = regions_of(
      mold.faces, unreached,
      [&](Eigen::Index f) { return rules.faces[static_cast<std::size_t>(f)].area_mm2; },
      [&](Eigen::Index a, Eigen::Index b) {
        return gap[static_cast<std::size_t>(a)] > gap[static_cast<std::size_t>(b)];
      });
  for (const Region& region : regions) {
    if (region.area_mm2 < unreached_min_area_mm2) {
      continue;
    }
    FormabilityFinding f;
    f.kind = "unreached";
    f.severity =
        region.area_mm2 >= unreached_warning_area_mm2 ? FindingSeverity::warning : FindingSeverity::note;
    f.position_mm = rules.faces[static_cast<std::size_t>(region.worst)].centroid;
    f.position_model = mold.placement.to_model(f.position_mm);
    f.measured = gap[static_cast<std::size_t>(region.worst)];
    f.threshold = reach_mm;
    f.unit = "mm";
    f.rule =
        fmt::format("the formed sheet must come within {:g} mm (1.5 h0) of the model's surface", reach_mm);
    f.faces = region.count;
    f.area_mm2 = region.area_mm2;
    const bool hidden = unreached[static_cast<std::size_t>(region.worst)] == 2;
    f.message = fmt::format(
        "unreached: {:.1f} mm2 of the model at {} stays {:.1f} mm from the sheet ({})", f.area_mm2,
        format_position(f.position_model), f.measured,
        hidden ? "an undercut: the sheet cannot reach it from above" : "the sheet bridges over it");
    out.push_back(std::move(f));
  }
}

void add_unvented_pockets(const FormedResult& r, std::vector<FormabilityFinding>& out)
{
  if (r.forest == nullptr || r.vents == nullptr) {
    return;
  }
  std::set<int> vented;
  for (const Vent& v : r.vents->vents) {
    vented.insert(v.pocket_id);
  }
  for (const int id : r.forest->vent_leaves()) {
    const AirPocket& pocket = r.forest->pockets[static_cast<std::size_t>(id)];
    if (pocket.plate_vented || vented.count(id) > 0) {
      continue;
    }
    FormabilityFinding f;
    f.kind = "unvented_pocket";
    f.severity = FindingSeverity::warning;
    f.position_mm = pocket.vent_point_mm;
    f.position_model = r.mold.placement.to_model(f.position_mm);
    f.measured = pocket.merged_volume_mm3;
    f.threshold = 0.0;
    f.unit = "mm3";
    f.rule = "every air pocket that closes on the model needs a vent";
    f.faces = static_cast<int>(pocket.triangles.size());
    f.message = fmt::format(
        "unvented_pocket: air pocket {} traps {:.1f} mm3 at model {} with no vent: the sheet will not reach "
        "the surface under it",
        id, f.measured, format_position(f.position_model));
    out.push_back(std::move(f));
  }
}

void add_stretch_beyond_compensation(const FormedResult& r, std::vector<FormabilityFinding>& out)
{
  if (r.pattern == nullptr || r.pattern->clamped_pixels == 0) {
    return;
  }
  const Pattern& pattern = *r.pattern;
  const FormedSheet& formed = r.formed;
  const auto n = formed.sheet.triangles.rows();
  // Clamped pixels hold exactly max_passes in their densest channel; their triangles are the region.
  std::vector<std::uint8_t> clamped(static_cast<std::size_t>(n), 0);
  std::vector<int> pixels(static_cast<std::size_t>(n), 0);
  const auto limit = static_cast<float>(r.max_passes);
  for (std::size_t p = 0; p < pattern.triangle.size(); ++p) {
    const int t = pattern.triangle[p];
    if (t < 0 || pattern.covered[p] == 0) {
      continue;
    }
    const float densest = *std::max_element(pattern.cmyk.begin() + static_cast<std::ptrdiff_t>(4 * p),
                                            pattern.cmyk.begin() + static_cast<std::ptrdiff_t>(4 * p + 4));
    if (densest >= limit) {
      clamped[static_cast<std::size_t>(t)] = 1;
      ++pixels[static_cast<std::size_t>(t)];
    }
  }
  const double pixel_area = pattern.pixel_mm() * pattern.pixel_mm();
  const auto regions = regions_of(
      formed.sheet.triangles, clamped,
      [&](Eigen::Index t) { return pixels[static_cast<std::size_t>(t)] * pixel_area; },
      [&](Eigen::Index a, Eigen::Index b) { return formed.area_ratio[a] > formed.area_ratio[b]; });
  for (const Region& region : regions) {
    FormabilityFinding f = at_sheet(r, region.worst);
    f.kind = "stretch_beyond_compensation";
    f.severity = FindingSeverity::warning;
    f.measured = formed.area_ratio[region.worst];
    f.threshold = r.max_passes;
    f.unit = "A'/A";
    f.rule = fmt::format("printed density times A'/A within {} passes", r.max_passes);
    f.faces = region.count;
    f.area_mm2 = region.area_mm2;
    f.message = fmt::format(
        "stretch_beyond_compensation: the sheet stretches to A'/A {:.1f} at model {}: {:.1f} mm2 of colour "
        "needs more than {} passes and prints lighter than the texture",
        f.measured, format_position(f.position_model), f.area_mm2, r.max_passes);
    out.push_back(std::move(f));
  }
}

}  // namespace

std::vector<FormabilityFinding> simulation_findings(const FormedResult& result)
{
  std::vector<FormabilityFinding> findings;
  add_thin_sheet(result, findings);
  add_webs(result, findings);
  add_unreached(result, findings);
  add_unvented_pockets(result, findings);
  add_stretch_beyond_compensation(result, findings);
  formability::sort_findings(findings);
  return findings;
}

}  // namespace thermoform::sim
