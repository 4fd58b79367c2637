#include "pockets/vents.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "output/output_file.hpp"

namespace thermoform::sim {

int holes_needed(double pocket_volume_mm3, const MachineProfile& machine, const VentOptions& options)
{
  const double capacity_mm3 = machine.vent_flow_cm3_per_s * 1000.0 * options.forming_seconds;
  return capacity_mm3 > 0.0 ? std::max(1, static_cast<int>(std::ceil(pocket_volume_mm3 / capacity_mm3))) : 1;
}

Vent vent_at(const SurfaceSample& s, const Placement& placement)
{
  Vent vent;
  vent.position_mm = s.closest_point_mm;
  vent.normal = s.normal.normalized();
  vent.position_model = placement.to_model(vent.position_mm);
  vent.normal_model = (placement.rotation.transpose() * vent.normal).normalized();
  vent.mold_face = s.mold_face;
  return vent;
}

VentPlan place_vents(const AirPocketForest& forest, const Positions3& final_positions_mm,
                     const CollisionTarget& target, const MachineProfile& machine, const Placement& placement,
                     const VentOptions& options)
{
  VentPlan plan;
  for (int id : forest.vent_leaves()) {
    const AirPocket& pocket = forest.pockets[id];
    if (pocket.plate_vented) {
      ++plan.plate_vented_pockets;
      continue;
    }
    if (pocket.vent_vertex < 0 || pocket.vent_vertex >= final_positions_mm.rows()) {
      plan.warnings.push_back(fmt::format("air pocket {}: no closing vertex recorded; no vent placed", id));
      continue;
    }
    // The closing point is a centroid of sheet vertices on the floor; on a concave
    // floor it lies just above it, and its nearest mold point is the floor's bottom.
    const Eigen::Vector3d at = pocket.vent_point_mm;
    const SurfaceSample s = target.nearest(at);
    if (s.mold_face < 0) {
      plan.warnings.push_back(
          fmt::format("air pocket {} ({:.1f} mm^3) closes on the bed at ({:.1f}, {:.1f}) mm: no vent in the "
                      "model; keep a "
                      "plate hole open there",
                      id, pocket.merged_volume_mm3, s.closest_point_mm.x(), s.closest_point_mm.y()));
      continue;
    }
    Vent vent = vent_at(s, placement);
    vent.pocket_id = id;
    vent.pocket_volume_mm3 = pocket.merged_volume_mm3;
    vent.holes_needed = holes_needed(pocket.merged_volume_mm3, machine, options);
    if (vent.holes_needed > 1) {
      plan.warnings.push_back(
          fmt::format("air pocket {} holds {:.0f} mm^3: one vent of {:.0f} cm^3/s cannot empty it in {:.1f} "
                      "s, it needs {} holes",
                      id, pocket.merged_volume_mm3, machine.vent_flow_cm3_per_s, options.forming_seconds,
                      vent.holes_needed));
    }
    plan.vents.push_back(vent);
  }
  return plan;
}

void write_vents_json(const std::string& path, const VentPlan& plan, const MachineProfile& machine)
{
  nlohmann::json vents = nlohmann::json::array();
  for (const Vent& v : plan.vents) {
    vents.push_back({{"pocket_id", v.pocket_id},
                     {"pocket_volume_mm3", v.pocket_volume_mm3},
                     {"position", {v.position_model.x(), v.position_model.y(), v.position_model.z()}},
                     {"normal", {v.normal_model.x(), v.normal_model.y(), v.normal_model.z()}},
                     {"position_machine_mm", {v.position_mm.x(), v.position_mm.y(), v.position_mm.z()}},
                     {"holes_needed", v.holes_needed}});
  }
  const nlohmann::json doc = {{"coordinates", "model"},
                              {"opening_diameter_mm", machine.vent_opening_mm},
                              {"channel_diameter_mm", machine.vent_channel_mm},
                              {"channel_depth_mm", machine.vent_channel_depth_mm},
                              {"plate_vented_pockets", plan.plate_vented_pockets},
                              {"warnings", plan.warnings},
                              {"vents", vents}};
  detail::write_text_file(path, doc.dump(2) + "\n");
}

}  // namespace thermoform::sim
