#pragma once
// DIR/formability.png: the model from above and from an oblique view with every finding marked by kind
// and number, a legend and a scale in mm (docs/formability.md).

#include <filesystem>
#include <string>
#include <vector>

#include "thermoform/sim/formability.hpp"
#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim {

/// Writes the picture atomically; `title` names the model. Throws InputError when it cannot be written.
void write_formability_png(const std::filesystem::path& path, const Mold& mold,
                           const std::vector<FormabilityFinding>& findings, const std::string& title);

}  // namespace thermoform::sim
