#pragma once
// The hook later plan stages (air pockets, vents) use to follow the forming.

#include <span>
#include <vector>

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim {

enum class Stage { loading, vacuum };

/// What an observer sees after each converged quasi-static step.
struct StepState {
  Stage stage = Stage::loading;
  int step = 0;                           ///< global step counter, monotonically increasing across stages
  double pressure_pa = 0.0;               ///< pressure difference applied in this step
  const Positions3& positions_mm;         ///< sheet vertex positions after this step
  const std::vector<int>& attached_step;  ///< per vertex, step it attached at, -1 if free
  std::span<const int> newly_attached;    ///< vertices that attached in this step
};

/// Receives every step of the simulation, in order, on the simulating thread.
class StepObserver {
 public:
  virtual ~StepObserver() = default;
  virtual void on_step(const StepState& state) = 0;
};

}  // namespace thermoform::sim
