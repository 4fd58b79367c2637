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

#include "thermoform/sim/profiles.hpp"
#include "thermoform/sim/simulation_settings.hpp"

#include "distance/collision_target.hpp"
#include "energies/membrane_energy.hpp"
#include "forming/formed_sheet.hpp"
#include "forming/step_observer.hpp"
#include "solver/newton_solver.hpp"

namespace thermoform::sim {

/// The forming's result: the statistics plan reports keep, and the formed sheet.
struct SimulationResult : FormingStats {
  FormedSheet formed;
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
  /// The Newton solver shows every system it solves to `observer` (not owned).
  void set_system_observer(SystemObserver* observer);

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
