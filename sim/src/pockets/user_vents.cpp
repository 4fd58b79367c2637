#include "pockets/user_vents.hpp"

#include <fmt/format.h>

#include <map>
#include <nlohmann/json.hpp>

#include "thermoform/base/strict_json.hpp"
#include "thermoform/sim/errors.hpp"

#include "distance/mold_distance.hpp"

namespace thermoform::sim {

namespace {

Eigen::Vector3d read_point(base::ObjectReader& vent, std::string_view key)
{
  const nlohmann::json& p = vent.value(key);
  if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number()) {
    vent.fail(std::string(key), "must be [x, y, z], three numbers in the model's coordinates");
  }
  return {p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
}

}  // namespace

std::vector<Eigen::Vector3d> read_user_vents(const std::filesystem::path& file)
{
  try {
    const nlohmann::json doc = base::read_json_file(file);
    base::ObjectReader r(doc, file.string());
    if (r.string_or("coordinates", "model") != "model") {
      r.fail("coordinates", "must be \"model\": vent positions are in the model's own coordinates");
    }
    // What a plan writes beside the vents: accepted, so its vents.json can be edited and read back.
    for (const char* key : {"opening_diameter_mm", "channel_diameter_mm", "channel_depth_mm",
                            "plate_vented_pockets", "warnings"}) {
      (void)r.optional_value(key);
    }
    const nlohmann::json& list = r.value("vents");
    if (!list.is_array()) {
      r.fail("vents", "must be an array of {\"position\": [x, y, z]}");
    }
    std::vector<Eigen::Vector3d> positions;
    for (std::size_t i = 0; i < list.size(); ++i) {
      base::ObjectReader vent(list[i], file.string(), fmt::format("vents[{}]", i));
      positions.push_back(read_point(vent, "position"));
      for (const char* key :
           {"pocket_id", "pocket_volume_mm3", "normal", "position_machine_mm", "holes_needed"}) {
        (void)vent.optional_value(key);
      }
      vent.finish();
    }
    r.finish();
    return positions;
  } catch (const base::JsonError& e) {
    throw InputError(e.what());
  }
}

VentPlan plan_user_vents(const std::vector<Eigen::Vector3d>& positions_model, const AirPocketForest& forest,
                         const FormedSheet& formed, const CollisionTarget& target,
                         const MachineProfile& machine, const Placement& placement,
                         const VentOptions& options)
{
  VentPlan plan;
  // The pockets that need a vent, by the sheet triangles of their region at birth.
  std::map<int, int> pocket_of_triangle;
  for (const int id : forest.vent_leaves()) {
    const AirPocket& pocket = forest.pockets[static_cast<std::size_t>(id)];
    if (pocket.plate_vented) {
      ++plan.plate_vented_pockets;
      continue;
    }
    for (const int t : pocket.triangles) {
      pocket_of_triangle[t] = id;
    }
  }
  Mold sheet_surface;
  sheet_surface.vertices_mm = formed.positions_mm;
  sheet_surface.faces = formed.sheet.triangles;
  const MoldDistance to_sheet(sheet_surface);
  std::map<int, int> vents_in_pocket;
  for (std::size_t i = 0; i < positions_model.size(); ++i) {
    const Eigen::Vector3d at = placement.to_machine(positions_model[i]);
    const SurfaceSample s = target.nearest(at);
    if (s.mold_face < 0) {
      plan.warnings.push_back(
          fmt::format("vent {} at model ({:.1f}, {:.1f}, {:.1f}) is nearest the bed, not the model: not cut",
                      i, positions_model[i].x(), positions_model[i].y(), positions_model[i].z()));
      continue;
    }
    Vent vent = vent_at(s, placement);
    const int triangle = to_sheet.nearest_on_mold(vent.position_mm).mold_face;
    const auto pocket = pocket_of_triangle.find(triangle);
    if (pocket == pocket_of_triangle.end()) {
      plan.warnings.push_back(
          fmt::format("vent {} at model ({:.1f}, {:.1f}, {:.1f}) lies under no air pocket "
                      "that needs a vent: it is cut but drains nothing",
                      i, vent.position_model.x(), vent.position_model.y(), vent.position_model.z()));
    } else {
      const AirPocket& p = forest.pockets[static_cast<std::size_t>(pocket->second)];
      vent.pocket_id = p.id;
      vent.pocket_volume_mm3 = p.merged_volume_mm3;
      vent.holes_needed = holes_needed(p.merged_volume_mm3, machine, options);
      ++vents_in_pocket[p.id];
    }
    plan.vents.push_back(vent);
  }
  for (const auto& [id, count] : vents_in_pocket) {
    const AirPocket& p = forest.pockets[static_cast<std::size_t>(id)];
    const int needed = holes_needed(p.merged_volume_mm3, machine, options);
    if (count < needed) {
      plan.warnings.push_back(
          fmt::format("air pocket {} holds {:.0f} mm^3 and needs {} vents to empty in {:.1f} s; "
                      "the vent file gives it {}",
                      id, p.merged_volume_mm3, needed, options.forming_seconds, count));
    }
  }
  return plan;
}

}  // namespace thermoform::sim
