// The experimental hinge bending term on the paper's cone: with it, a change
// of round-off size in the input no longer moves the formed sheet (docs/sim.md).
#include <cstdio>

#include <gtest/gtest.h>

#include "thermoform/sim/mold_distance.hpp"
#include "thermoform/sim/mold_shapes.hpp"
#include "thermoform/sim/profile_loader.hpp"
#include "thermoform/sim/sheet_mesher.hpp"
#include "thermoform/sim/simulation.hpp"

namespace thermoform::sim {
namespace {

struct ConeRun {
  Positions3 positions;
  SimulationResult result;
};

ConeRun form_cone(double bending_n_mm, double yield_scale)
{
  const auto config = default_config_dir();
  MaterialProfile material = resolve_material("pe-1mm", config);
  const MachineProfile machine = resolve_machine("paper-former", config);
  material.yield_stress_pa *= yield_scale;
  static const Mold mold = make_truncated_cone(30.0, 10.0, 20.0, 128, machine);
  static const MoldDistance distance(mold);
  SimulationSettings settings;
  settings.bending_stiffness_n_mm = bending_n_mm;
  Simulation simulation(make_sheet_mesh(machine.working_area_x_mm, machine.working_area_y_mm, 4.0), distance,
                        material, machine, settings);
  ConeRun run;
  run.result = simulation.run();
  run.positions = run.result.formed.positions_mm;
  return run;
}

double max_displacement(const Positions3& a, const Positions3& b)
{
  return (a - b).rowwise().norm().maxCoeff();
}

TEST(Bending, MakesTheConeInsensitiveToARoundOffSizedChange)
{
  constexpr double perturbation = 1e-12;  // relative change of sigma0
  const ConeRun membrane = form_cone(0.0, 1.0);
  const ConeRun membrane_perturbed = form_cone(0.0, 1.0 + perturbation);
  const ConeRun bent = form_cone(0.03, 1.0);
  const ConeRun bent_perturbed = form_cone(0.03, 1.0 + perturbation);
  const double membrane_move = max_displacement(membrane.positions, membrane_perturbed.positions);
  const double bent_move = max_displacement(bent.positions, bent_perturbed.positions);
  std::printf(
      "sigma0 x (1 + 1e-12) moves the formed cone sheet by up to %.4f mm as a membrane, %.6f mm "
      "with 0.03 N mm bending\n",
      membrane_move, bent_move);
  // Without this the perturbation would prove nothing: the membrane must feel it.
  EXPECT_GT(membrane_move, 0.01) << "the perturbation no longer moves the pure membrane";
  EXPECT_LT(bent_move, 1e-3);
  EXPECT_TRUE(bent.result.converged);
  EXPECT_GE(bent.result.attached_fraction, 0.99);
}

}  // namespace
}  // namespace thermoform::sim
