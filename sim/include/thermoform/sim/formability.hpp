#pragma once
// The geometric formability check behind `thermoform-sim check` and the first stage of the plan
// (docs/formability.md): does the part fit the machine, can the sheet reach every face from above,
// and do the walls have draft. Geometry only, no simulation: fast enough to run before every plan.

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "thermoform/base/enum_names.hpp"
#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/plan_options.hpp"
#include "thermoform/sim/profiles.hpp"

namespace thermoform::sim {

/// error: the plan cannot be used as is (the part does not fit); warning: the forming will likely show
/// it; note: worth knowing. Ordered worst first.
enum class FindingSeverity { error, warning, note };
constexpr std::array<base::EnumName<FindingSeverity>, 3> enum_names(FindingSeverity)
{
  return {{{FindingSeverity::error, "error"},
           {FindingSeverity::warning, "warning"},
           {FindingSeverity::note, "note"}}};
}

/// One finding: a rule the model breaks, where, and by how much.
struct FormabilityFinding {
  std::string kind;  ///< working_area, draw_depth, clamp_margin, undercut, shadowed, narrow_gap, draft
  FindingSeverity severity = FindingSeverity::note;
  Eigen::Vector3d position_model = Eigen::Vector3d::Zero();  ///< in the model file's own frame and units
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();     ///< machine frame (docs/architecture.md)
  double measured = 0.0;                                     ///< the value the rule compares, in `unit`
  double threshold = 0.0;                                    ///< the rule's limit, in `unit`
  std::string unit;                                          ///< "mm" or "deg"
  std::string rule;                                          ///< e.g. "draft >= 3 deg"
  int faces = 0;          ///< mold faces in the region (0 for whole-part rules such as the fit)
  double area_mm2 = 0.0;  ///< their area
  std::string message;    ///< one line naming the finding, its position and value
};

/// Every finding for `mold` on `machine`, worst severity first, then by kind and area (largest first).
/// Faces breaking the same rule that share an edge are one finding; its position is the centroid of
/// the region's worst face. The mold need not fit the machine (load it with check_machine_fit off).
[[nodiscard]] std::vector<FormabilityFinding> check_formability(const Mold& mold,
                                                                const MachineProfile& machine);

/// formability.json's text: the model, the machine's rules and every finding. Deterministic.
[[nodiscard]] std::string formability_json(const Mold& mold, const MachineProfile& machine,
                                           const std::vector<FormabilityFinding>& findings);

/// The first error finding, or nullptr (findings as check_formability() orders them).
[[nodiscard]] const FormabilityFinding* first_error(const std::vector<FormabilityFinding>& findings);

/// A plan refused because of an error finding; what() is the finding's one-line message. An InputError,
/// so the daemon answers it as a user error.
class FormabilityError : public InputError {
 public:
  explicit FormabilityError(const std::string& message) : InputError(message) {}
};

/// `thermoform-sim check`: the model and the profiles as the plan reads them (only the options material,
/// machine, units, fit_mm and up matter).
struct CheckRequest {
  std::filesystem::path model_path;
  std::filesystem::path out_dir;     ///< where formability.json goes
  std::filesystem::path config_dir;  ///< empty: default_config_dir()
  PlanOptions options;
};

struct CheckReport {
  MachineProfile machine;
  int mold_triangles = 0;
  std::vector<FormabilityFinding> findings;
  std::filesystem::path json_path;  ///< DIR/formability.json
  std::filesystem::path png_path;   ///< DIR/formability.png: the findings marked on the model
  double check_seconds = 0.0;       ///< the checks alone, without loading and writing
};

/// Loads the model (without the fit errors the plan's loader raises), runs check_formability() and
/// writes DIR/formability.json and DIR/formability.png atomically. Throws InputError for a bad model,
/// profile, option or an unwritable DIR; error findings are reported, not thrown.
[[nodiscard]] CheckReport run_check(const CheckRequest& request);

}  // namespace thermoform::sim
