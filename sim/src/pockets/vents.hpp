#pragma once
// Vent holes (Sec. 5.3): one under the point where each remaining pocket
// closed, narrow along the surface normal, wide and vertical below.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"

#include "distance/collision_target.hpp"
#include "pockets/air_pockets.hpp"

namespace thermoform::sim {

struct Vent {
  int pocket_id = -1;
  double pocket_volume_mm3 = 0.0;                         ///< merged volume the vent exhausts
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  ///< opening on the mold surface, machine frame
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();      ///< outward surface normal, machine frame
  Eigen::Vector3d position_model =
      Eigen::Vector3d::Zero();  ///< the same point in the model's own coordinates
  Eigen::Vector3d normal_model = Eigen::Vector3d::UnitZ();
  int mold_face = -1;
  int holes_needed = 1;  ///< holes of the profile's flow capacity to exhaust the pocket in forming_seconds
};

struct VentOptions {
  /// How long the sheet takes to form under vacuum: a pocket must empty in this time.
  double forming_seconds = 1.0;
};

struct VentPlan {
  std::vector<Vent> vents;
  int plate_vented_pockets = 0;  ///< pockets left to the fixing plate's holes
  std::vector<std::string> warnings;
};

/// Holes of the machine's flow capacity that exhaust `pocket_volume_mm3` within options.forming_seconds
/// (at least 1).
[[nodiscard]] int holes_needed(double pocket_volume_mm3, const MachineProfile& machine,
                               const VentOptions& options);

/// A vent at the mold point `s` (its normal there), in the machine and the model frame; no pocket yet.
[[nodiscard]] Vent vent_at(const SurfaceSample& s, const Placement& placement);

/// Places one vent per pocket that needs one (AirPocketForest::vent_leaves()
/// not plate-vented): at the mold point nearest the pocket's vent vertex in
/// its final position, with that point's normal. A pocket that closes on the
/// bed gets no vent (a warning). A pocket needing more holes than one at
/// `machine.vent_flow_cm3_per_s` within `options.forming_seconds` gets a warning.
[[nodiscard]] VentPlan place_vents(const AirPocketForest& forest, const Positions3& final_positions_mm,
                                   const CollisionTarget& target, const MachineProfile& machine,
                                   const Placement& placement, const VentOptions& options = {});

/// Writes the vents (position and normal in model coordinates, pocket id and
/// volume, holes needed) as JSON to `path`, via a temporary file.
void write_vents_json(const std::string& path, const VentPlan& plan, const MachineProfile& machine);

}  // namespace thermoform::sim
