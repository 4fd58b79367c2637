#pragma once
// The plan behind `thermoform-sim plan` and the daemon's worker: load the model and the profiles,
// mesh the sheet, simulate loading and vacuum, then the stages after forming (air pockets, vents,
// the vented model, the pattern and the pictures), and write every output atomically.

#include <atomic>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "thermoform/sim/formability.hpp"
#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/kit.hpp"
#include "thermoform/sim/plan_options.hpp"
#include "thermoform/sim/profiles.hpp"
#include "thermoform/sim/simulation_settings.hpp"

namespace thermoform::sim {

struct PlanRequest {
  std::filesystem::path model_path;
  std::filesystem::path out_dir;     ///< where summary.json and the other outputs go
  std::filesystem::path config_dir;  ///< empty: default_config_dir()
  PlanOptions options;
};

/// Wall time of one pipeline stage.
struct StageTime {
  std::string name;
  double seconds = 0.0;
};

/// What the stages after forming did, for summary.json and the benchmark.
/// The predicted colour error (docs/pattern.md): CIEDE2000 between what the formed sheet shows and
/// the texture, over the covered model surface, weighted by area.
struct ColorErrorSummary {
  double threshold_de = 5.0;
  double mean_de = 0.0;         ///< with colour compensation
  double p95_de = 0.0;          ///< with colour compensation
  double fraction_above = 0.0;  ///< with colour compensation: area fraction above threshold_de
  double mean_de_uncompensated = 0.0;
  double p95_de_uncompensated = 0.0;
  double fraction_above_uncompensated = 0.0;
  bool plan_compensates = true;     ///< false with --no-color-compensation
  double model_area_mm2 = 0.0;      ///< the model's surface above the bed
  double unreached_area_mm2 = 0.0;  ///< of it, what the coloured sheet does not cover
};

struct PostFormingSummary {
  int pockets_raw = 0;
  int pockets_kept = 0;
  int pockets_plate_vented = 0;
  int vent_count = 0;
  int pattern_width_px = 0;
  int pattern_height_px = 0;
  double pattern_dpi = 0.0;
  int pattern_passes = 0;
  double vented_model_volume_mm3 = 0.0;
  double model_volume_mm3 = 0.0;
  double pockets_seconds = 0.0;  ///< tracking during the vacuum stage, plus merging
  double vents_seconds = 0.0;
  double vented_model_seconds = 0.0;
  double pattern_seconds = 0.0;
  double outputs_seconds = 0.0;   ///< PNG, TIFF, PDF and pictures
  double kit_seconds = 0.0;       ///< the fabrication kit (plate, spacer, pin holes, kit.3mf, assembly.png)
  double findings_seconds = 0.0;  ///< the simulation's formability findings
  std::optional<KitSummary> kit;  ///< set when the kit was asked for (written or not, with the reason)
  ColorErrorSummary color_error;
  double color_error_seconds = 0.0;  ///< the prediction and color_error.png
  double preview_seconds = 0.0;      ///< preview.png (rendering and composing)
  double gltf_seconds = 0.0;         ///< formed.glb
  std::vector<std::string> files;
  std::vector<std::string> warnings;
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
  FormingStats result;
  std::vector<StageTime> stage_times;  ///< load, mesh, write (the simulation stages are in result)
  std::vector<std::string> warnings;   ///< Mold::notes, then the simulation's, then the later stages'
  std::filesystem::path summary_path;
  std::filesystem::path sheet_path;
  std::optional<PostFormingSummary> post_forming;  ///< set once the stages after forming have run
  /// The geometric checks (run before the simulation), then the simulation's findings, in
  /// check_formability()'s order.
  std::vector<FormabilityFinding> formability;
  std::filesystem::path formability_path;  ///< DIR/formability.json
};

/// The whole plan. Thread-safe for distinct requests; throws InputError on bad input (nothing is
/// written then) and Cancelled when *cancel turns true. Options are checked before any long work.
/// The geometric formability checks run right after loading: an error finding throws FormabilityError
/// naming it, after DIR/formability.json was written (the only output then); warnings do not stop it.
[[nodiscard]] PlanReport run_plan(const PlanRequest& request, const ProgressCallback& progress = {},
                                  const std::atomic<bool>* cancel = nullptr);

/// summary.json's text. Without `with_timings` every "seconds" field is left
/// out, so two runs of the same input give identical text.
[[nodiscard]] std::string summary_json(const PlanReport& report, bool with_timings = true);

}  // namespace thermoform::sim
