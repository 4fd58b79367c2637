#pragma once
// What the simulation shows about formability (docs/formability.md, "From the simulation"): sheet thinned
// towards tearing, sheet folded into a web, mold surface the sheet never reaches, air pockets left
// without a vent, and stretch beyond what the pattern's passes can compensate.

#include <vector>

#include "thermoform/sim/formability.hpp"
#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"

#include "distance/collision_target.hpp"
#include "forming/formed_sheet.hpp"
#include "pattern/pattern.hpp"
#include "pockets/air_pockets.hpp"
#include "pockets/vents.hpp"

namespace thermoform::sim {

/// A formed sheet and what the stages after forming made of it. The pointers may be null (no pockets
/// tracked, no pattern computed): their findings are then left out.
struct FormedResult {
  const Mold& mold;
  const CollisionTarget& target;  ///< the mold and the bed
  const FormedSheet& formed;
  const MachineProfile& machine;
  const MaterialProfile& material;
  const AirPocketForest* forest = nullptr;
  const VentPlan* vents = nullptr;  ///< the vents that are cut
  const Pattern* pattern = nullptr;
  int max_passes = 8;  ///< PatternOptions::max_passes the pattern was clamped to
};

/// The findings thin_sheet, web, unreached, unvented_pocket and stretch_beyond_compensation, in the order
/// sort_findings() gives. Positions are where the sheet (or the pocket, or the unreached surface) is.
[[nodiscard]] std::vector<FormabilityFinding> simulation_findings(const FormedResult& result);

}  // namespace thermoform::sim
