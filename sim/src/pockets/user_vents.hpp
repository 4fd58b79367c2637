#pragma once
// The user's own vents (`plan --vents-file FILE`, docs/vents.md): added, moved or removed by editing a
// plan's DIR/vents.json, for instance to keep vents off a visible face. They replace the placed vents, are
// checked against the pocket forest (a pocket that needs a vent and has none becomes an unvented_pocket
// finding) and are cut into the vented model.

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"

#include "distance/collision_target.hpp"
#include "forming/formed_sheet.hpp"
#include "pockets/air_pockets.hpp"
#include "pockets/vents.hpp"

namespace thermoform::sim {

/// The vent positions of `file` in the model's own coordinates: DIR/vents.json's layout (its "vents",
/// each with a "position"; the other keys a plan writes are accepted and recomputed). Throws InputError
/// naming the file and the field.
[[nodiscard]] std::vector<Eigen::Vector3d> read_user_vents(const std::filesystem::path& file);

/// Vents at the user's positions: each moved to the nearest point of the model (a position nearest the
/// bed is left out with a warning) and given to the pocket that needs a vent whose region holds the
/// formed sheet over it (pocket_id -1: no such pocket, a warning). A pocket with fewer vents than
/// holes_needed() gets a warning.
[[nodiscard]] VentPlan plan_user_vents(const std::vector<Eigen::Vector3d>& positions_model,
                                       const AirPocketForest& forest, const FormedSheet& formed,
                                       const CollisionTarget& target, const MachineProfile& machine,
                                       const Placement& placement, const VentOptions& options = {});

}  // namespace thermoform::sim
