#pragma once
// The plan stages after forming, in one call for `thermoform-sim plan`: the
// air-pocket forest (followed during the simulation), vents, the vented
// model, the pattern and the pictures, all written into the output folder.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "thermoform/sim/air_pockets.hpp"
#include "thermoform/sim/collision_target.hpp"
#include "thermoform/sim/formed_sheet.hpp"
#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/pattern.hpp"
#include "thermoform/sim/profiles.hpp"
#include "thermoform/sim/step_observer.hpp"
#include "thermoform/sim/vents.hpp"

namespace thermoform::sim {

/// The CLI's options for these stages.
struct PatternPlanOptions {
  double vent_threshold_mm3 = 1.0;  ///< --vent-threshold-mm3
  bool vents = true;                ///< false: --no-vents (no vented_model.stl, vents.json still lists none)
  TextureRequest texture;           ///< --texture, --color, --grid-texture
  PatternOptions pattern;           ///< --dpi, --no-color-compensation
  VentOptions vent;
  std::string title;  ///< printed on the PDF
};

/// What the stages did, for summary.json and the benchmark.
struct PatternPlanResult {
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
  double outputs_seconds = 0.0;  ///< PNG, TIFF, PDF and pictures
  std::vector<std::string> files;
  std::vector<std::string> warnings;
  AirPocketForest forest;
  VentPlan vent_plan;
};

/// Attach observer() to the simulation before it runs, then call write().
class PatternPlan {
 public:
  /// Keeps a copy of `sheet` for the tracker. Validates the options
  /// (InputError for a negative threshold or dpi out of range).
  PatternPlan(SheetMesh sheet, PatternPlanOptions options);
  PatternPlan(const PatternPlan&) = delete;
  PatternPlan& operator=(const PatternPlan&) = delete;

  [[nodiscard]] StepObserver& observer() { return tracker_; }

  /// Resolves the texture first (so a bad texture fails before long work
  /// when called early), then writes DIR/air_pockets.json, vents.json,
  /// vented_model.stl (unless --no-vents), pattern.png, pattern_pass_N.tiff,
  /// pattern.pdf, stretch_map.png and vents_preview.png. `target` is the
  /// mold's distance (MoldDistance); `material`'s thickness sets the gap
  /// below which a pocket is a sliver (sliver_gap_mm). Throws InputError for bad input.
  PatternPlanResult write(const std::filesystem::path& dir, const Mold& mold, const CollisionTarget& target,
                          const FormedSheet& formed, const MachineProfile& machine,
                          const MaterialProfile& material);

  /// The texture, resolved once; call before the simulation to fail fast.
  const PatternTexture& texture(const Mold& mold);

 private:
  SheetMesh sheet_;  // before tracker_, which refers to it
  PatternPlanOptions options_;
  AirPocketTracker tracker_;
  std::unique_ptr<PatternTexture> texture_;
};

}  // namespace thermoform::sim
