#pragma once
// The pattern and vent stages' hooks into the plan pipeline (plan.cpp), and
// their part of summary.json (private: nlohmann stays inside sim/src).

#include <filesystem>
#include <nlohmann/json.hpp>

#include "thermoform/sim/pattern_plan.hpp"
#include "thermoform/sim/plan.hpp"

namespace thermoform::sim::detail {

/// {"air_pockets": {...}, "vents": {...}, "pattern": {...}[, "stage_seconds": {...}]}.
[[nodiscard]] nlohmann::json pattern_plan_summary(const PatternPlanResult& result, bool with_timings);

/// Before the simulation: builds report.pattern_plan from the request, resolves
/// the texture (so a bad one fails before the long work) and adds the
/// air-pocket tracker to report.request.observers. No-op when disabled.
void start_pattern_stages(PlanReport& report, const SheetMesh& sheet);

/// After the simulation: writes the stages' files into `dir` (the plan's
/// temporary directory), fills report.pattern and appends its warnings.
void write_pattern_stages(PlanReport& report, const std::filesystem::path& dir);

}  // namespace thermoform::sim::detail
