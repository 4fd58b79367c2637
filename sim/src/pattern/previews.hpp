#pragma once
// Pictures people look at instead of reading numbers.

#include <string>

#include "thermoform/sim/geometry.hpp"

#include "pattern/pattern.hpp"
#include "pockets/air_pockets.hpp"
#include "pockets/vents.hpp"

namespace thermoform::sim {

/// The area ratio A'/A over the flat sheet (as Fig. 6c), a color bar with
/// its scale on the right. PNG via cairo; throws std::runtime_error naming
/// the path on failure.
void write_stretch_map_png(const std::string& path, const Pattern& pattern);

/// Top view of the mold over the working area: the model shaded by slope,
/// the outlines of the kept pockets at their birth and the vents numbered by
/// pocket. `px_per_mm` sets the size.
void write_vents_preview_png(const std::string& path, const Mold& mold, const SheetMesh& sheet,
                             const AirPocketForest& forest, const VentPlan& vents, double px_per_mm = 6.0);

}  // namespace thermoform::sim
