#pragma once
// The simulation's result: the sheet as it ends up on the mold.

#include <Eigen/Core>
#include <vector>

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim {

struct FormedSheet {
  SheetMesh sheet;                 ///< the flat rest mesh the pattern is drawn on
  Positions3 positions_mm;         ///< final vertex positions, machine frame
  std::vector<int> attached_step;  ///< per vertex, step it attached at, -1 if never
  Eigen::VectorXd area_ratio;      ///< per triangle, formed area / rest area (A'/A)
  Eigen::VectorXd thickness_mm;    ///< per triangle, from volume conservation
};

}  // namespace thermoform::sim
