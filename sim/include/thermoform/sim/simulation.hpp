#pragma once
// The forming simulation of Sec. 4: the sheet is lowered onto the mold in
// quasi-static loading steps, then the pressure difference is ramped up until
// the sheet has attached. Each step: Newton on the force balance, then the
// plastic update.

#include <atomic>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "thermoform/sim/collision_target.hpp"
#include "thermoform/sim/formed_sheet.hpp"
#include "thermoform/sim/membrane_energy.hpp"
#include "thermoform/sim/newton_solver.hpp"
#include "thermoform/sim/profiles.hpp"
#include "thermoform/sim/step_observer.hpp"

namespace thermoform::sim {

/// Thrown by Simulation::run() when the cancel flag was raised.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("simulation cancelled") {}
};

/// Called with the overall fraction done in [0, 1] and the stage name.
using ProgressCallback = std::function<void(double fraction, std::string_view stage)>;

struct SimulationSettings {
  int threads = 2;
  double loading_step_mm = 2.0;       ///< clip descent per loading step once the sheet can touch the mold
  double initial_pressure_pa = 20.0;  ///< first vacuum step; ramped geometrically to the machine maximum
  int pressure_ramp_steps = 16;
  int max_hold_steps = 30;              ///< steps at maximum pressure while vertices still attach
  int idle_hold_steps = 3;              ///< stop holding after this many steps without a new attachment
  double friction_smoothing_mm = 1e-3;  ///< IPC's eps_v as a displacement per step
  double step_fraction =
      0.9;  ///< a free vertex moves at most this fraction of its distance to the mold per update
  double residual_relative = 1e-3;  ///< Newton tolerance relative to the step's force scale
  int max_newton_iterations = 100;
  /// Hinge bending stiffness (N mm) that keeps hoop-compressed regions from
  /// wrinkling at the mesh scale; 0 is the paper's pure membrane.
  double bending_stiffness_n_mm = 0.0;
  /// Eq. 2 in compression too (the paper), or the tension field: compressed
  /// directions wrinkle below the mesh scale and carry no stress.
  CompressionModel compression = CompressionModel::elastic;
  /// After the first step at full pressure, a free vertex moving more than this
  /// many sheet thicknesses in one step means a region is blowing up: the hold
  /// stops and keeps the step before (a warning says where).
  double blowup_move_factor = 2.0;
};

/// Per-stage counters for the plan summary and the benchmark.
struct StageStats {
  int steps = 0;
  int newton_iterations = 0;
  int factorizations = 0;
  double seconds = 0.0;
  double max_residual_n = 0.0;  ///< largest final residual of any step
  bool converged = true;        ///< every step's Newton solve converged
  long long distance_queries = 0;
};

struct SimulationResult {
  FormedSheet formed;
  StageStats loading;
  StageStats vacuum;
  bool converged = false;
  double final_residual_n = 0.0;
  double final_pressure_pa = 0.0;
  double attached_fraction = 0.0;  ///< attached / non-clamped vertices
  double max_area_ratio = 0.0;
  double min_thickness_mm = 0.0;
  int area_preserving_fallbacks = 0;  ///< plastic updates that needed the non-area-preserving flow
  std::vector<std::string> warnings;
};

class Simulation {
 public:
  /// Simulates `sheet` (rest mesh, clamped boundary) against `target` (kept by
  /// reference; must outlive the simulation). Throws InputError for a sheet
  /// without free vertices.
  Simulation(SheetMesh sheet, const CollisionTarget& target, MaterialProfile material, MachineProfile machine,
             SimulationSettings settings = {});
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// Observers see every step in order on the simulating thread (not owned).
  void add_observer(StepObserver* observer) { observers_.push_back(observer); }
  void set_progress(ProgressCallback progress) { progress_ = std::move(progress); }
  /// When *cancel becomes true, run() throws Cancelled at the next step.
  void set_cancel(const std::atomic<bool>* cancel) { cancel_ = cancel; }

  /// Loading then vacuum; returns the formed sheet and the statistics.
  SimulationResult run();
  /// The stages one by one (run() calls them in this order, then finish()).
  void run_loading();
  void run_vacuum();
  [[nodiscard]] SimulationResult finish();

  [[nodiscard]] const Positions3& positions_mm() const;

 private:
  struct State;
  void notify(Stage stage, const std::vector<int>& newly);
  void check_cancel() const;
  void report(double fraction, std::string_view stage) const;

  std::unique_ptr<State> state_;
  std::vector<StepObserver*> observers_;
  ProgressCallback progress_;
  const std::atomic<bool>* cancel_ = nullptr;
};

}  // namespace thermoform::sim
