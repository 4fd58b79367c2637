#pragma once
// summary.json's part for the pattern and vent stages (private: nlohmann stays inside sim/src).

#include <nlohmann/json.hpp>

#include "thermoform/sim/pattern_plan.hpp"

namespace thermoform::sim::detail {

/// {"air_pockets": {...}, "vents": {...}, "pattern": {...}, "stage_seconds": {...}} for summary.json.
[[nodiscard]] nlohmann::json pattern_plan_summary(const PatternPlanResult& result);

}  // namespace thermoform::sim::detail
