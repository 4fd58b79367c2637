#pragma once
// The planning pipeline behind `thermoform-sim plan` (and the daemon's worker):
// load the inputs, mesh the sheet, simulate loading and vacuum, write the
// outputs. Each stage is its own function so later stages (air pockets as a
// step observer, then vents and the pattern) can be added between them.

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/mold_loader.hpp"
#include "thermoform/sim/pattern_plan.hpp"
#include "thermoform/sim/profiles.hpp"
#include "thermoform/sim/simulation.hpp"
#include "thermoform/sim/step_observer.hpp"

namespace thermoform::sim {

struct PlanRequest {
  std::filesystem::path model_path;
  std::string material = "pe-1mm";       ///< profile name in <config>/materials or a path
  std::string machine = "paper-former";  ///< profile name in <config>/machines or a path
  MoldLoadOptions load;                  ///< --units, --fit-mm, --up
  double max_triangle_area_mm2 = 2.0;    ///< --max-triangle-area
  std::filesystem::path out_dir;         ///< where summary.json and sheet_formed.ply go
  std::filesystem::path config_dir;      ///< empty: default_config_dir()
  SimulationSettings settings;
  std::vector<StepObserver*> observers;  ///< extra per-step hooks (not owned)
  bool pattern_stages = true;            ///< air pockets, vents, vented model, pattern (pattern_plan.hpp)
  PatternPlanOptions pattern;            ///< their options
};

/// Wall time of one pipeline stage.
struct StageTime {
  std::string name;
  double seconds = 0.0;
};

struct PlanReport {
  PlanRequest request;
  Mold mold;
  MaterialProfile material;
  MachineProfile machine;
  int sheet_vertices = 0;
  int sheet_triangles = 0;
  int clamped_vertices = 0;
  double sheet_min_angle_deg = 0.0;
  double sheet_max_area_mm2 = 0.0;
  SimulationResult result;
  std::vector<StageTime> stage_times;  ///< load, mesh, (simulation stages are in result), write
  std::vector<std::string> warnings;   ///< Mold::notes, then the simulation's warnings
  std::filesystem::path summary_path;
  std::filesystem::path sheet_path;
  std::shared_ptr<PatternPlan> pattern_plan;  ///< the post-forming stages, when request.pattern_stages
  PatternPlanResult pattern;                  ///< what they did and wrote
};

/// Stage 1: profiles and the mold. Throws InputError naming the file and problem.
void load_plan_inputs(PlanReport& report);
/// Stage 2: the working area's sheet mesh. Throws InputError for a bad area bound.
[[nodiscard]] SheetMesh mesh_plan_sheet(PlanReport& report);
/// Stage 3: loading and vacuum against the mold plus bed; request.observers see every step.
void simulate_plan(PlanReport& report, SheetMesh sheet, const ProgressCallback& progress,
                   const std::atomic<bool>* cancel);
/// Stage 4: DIR/summary.json and DIR/sheet_formed.ply, written into a fresh
/// DIR/.tmp-* directory and renamed into place so DIR never holds half a
/// result. Throws InputError when DIR cannot be created or written.
void write_plan_outputs(PlanReport& report);

/// The whole pipeline. Thread-safe for distinct requests; throws InputError on
/// bad input (nothing is written then) and Cancelled when *cancel turns true.
[[nodiscard]] PlanReport run_plan(const PlanRequest& request, const ProgressCallback& progress = {},
                                  const std::atomic<bool>* cancel = nullptr);

/// summary.json's text. Without `with_timings` every "seconds" field is left
/// out, so two runs of the same input give identical text.
[[nodiscard]] std::string summary_json(const PlanReport& report, bool with_timings = true);

/// Writes `formed` as an ASCII PLY: per vertex the formed position (x, y, z),
/// the rest position (rest_x, rest_y), attached (0/1) and attach_step (-1:
/// never); per face area_ratio and thickness_mm. Throws InputError naming `path`.
void write_formed_sheet_ply(const FormedSheet& formed, const std::filesystem::path& path);

}  // namespace thermoform::sim
