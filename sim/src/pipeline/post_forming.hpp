#pragma once
// The plan stages after forming: the air-pocket forest (followed during the simulation), vents,
// the vented model, the pattern and the pictures, all written into the output folder.

#include <filesystem>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "thermoform/sim/formability.hpp"
#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/plan.hpp"
#include "thermoform/sim/profiles.hpp"

#include "distance/collision_target.hpp"
#include "forming/formed_sheet.hpp"
#include "forming/step_observer.hpp"
#include "pattern/pattern.hpp"
#include "pockets/air_pockets.hpp"
#include "pockets/vents.hpp"

namespace thermoform::sim {

/// What the stages are asked to do (from PlanOptions, or set directly by the benchmark).
struct PostFormingOptions {
  double vent_threshold_mm3 = 1.0;
  bool vents = true;  ///< false: no vented_model.stl, vents.json still lists none
  /// The user's vent positions (model coordinates, read_user_vents()): they replace the placed vents.
  std::optional<std::vector<Eigen::Vector3d>> user_vents;
  TextureRequest texture;
  PatternOptions pattern;
  VentOptions vent;
  std::string title;  ///< printed on the PDF
  bool kit = false;   ///< DIR/kit/ and the pin holes (plan's default is on; the benchmark leaves it off)
};

/// The stages' summary plus the pockets and vents themselves.
struct PostFormingResult : PostFormingSummary {
  AirPocketForest forest;
  VentPlan vent_plan;
  std::vector<FormabilityFinding> findings;  ///< the simulation's (simulation_findings())
};

/// Attach observer() to the simulation before it runs, then call write().
class PostFormingStages {
 public:
  /// Keeps a copy of `sheet` for the tracker.
  PostFormingStages(SheetMesh sheet, PostFormingOptions options);
  PostFormingStages(const PostFormingStages&) = delete;
  PostFormingStages& operator=(const PostFormingStages&) = delete;

  [[nodiscard]] StepObserver& observer() { return tracker_; }

  /// The air pockets (merged, plate-vented marked) and the vents they need, writing nothing: the
  /// first stage of write(), and what `bench --compare` compares.
  PostFormingResult pockets_and_vents(const Mold& mold, const CollisionTarget& target,
                                      const FormedSheet& formed, const MachineProfile& machine,
                                      const MaterialProfile& material);

  /// Resolves the texture first (so a bad texture fails before long work
  /// when called early), then writes DIR/air_pockets.json, vents.json,
  /// vented_model.stl (unless vents are off), pattern.png, pattern_pass_N.tiff,
  /// pattern.pdf, stretch_map.png, vents_preview.png, color_error.png, preview.png and formed.glb
  /// (docs/pattern.md). `target` is the
  /// mold's distance (MoldDistance); `material`'s thickness sets the gap
  /// below which a pocket is a sliver (sliver_gap_mm). Throws InputError for bad input.
  PostFormingResult write(const std::filesystem::path& dir, const Mold& mold, const CollisionTarget& target,
                          const FormedSheet& formed, const MachineProfile& machine,
                          const MaterialProfile& material);

  /// The texture, resolved once; call before the simulation to fail fast.
  const PatternTexture& texture(const Mold& mold);
  [[nodiscard]] const PostFormingOptions& options() const { return options_; }

 private:
  SheetMesh sheet_;  // before tracker_, which refers to it
  PostFormingOptions options_;
  AirPocketTracker tracker_;
  std::unique_ptr<PatternTexture> texture_;
};

/// summary.json's part for these stages:
/// {"air_pockets": {...}, "vents": {...}, "pattern": {...}[, "stage_seconds": {...}]}.
[[nodiscard]] nlohmann::json post_forming_summary_json(const PostFormingSummary& summary, bool with_timings);

/// summary.json's "kit": {"written": false, "reason"} or the pins (plate hole, machine and model
/// frames), the vents' drains, the spacer height, the plate and the clearances (docs/kit.md).
[[nodiscard]] nlohmann::json kit_summary_json(const KitSummary& kit);

}  // namespace thermoform::sim
