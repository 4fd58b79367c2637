// A change of round-off size in the input on the paper's cone: it moves the
// formed sheet by a millimetre only when Newton steps stop at the iteration cap
// unconverged, with or without the experimental hinge bending term, and not at
// all with the experimental tension field (docs/sim.md).
#include <cstdio>

#include <gtest/gtest.h>

#include "thermoform/sim/profile_loader.hpp"

#include "distance/mold_distance.hpp"
#include "forming/simulation.hpp"
#include "mesh/mold_shapes.hpp"
#include "mesh/sheet_mesher.hpp"

namespace thermoform::sim {
namespace {

struct ConeRun {
  Positions3 positions;
  SimulationResult result;
};

ConeRun form_cone(double bending_n_mm, double yield_scale, int max_newton_iterations,
                  MembraneModel membrane = MembraneModel::paper)
{
  const auto config = default_config_dir();
  MaterialProfile material = resolve_material("pe-1mm", config);
  const MachineProfile machine = resolve_machine("paper-former", config);
  material.yield_stress_pa *= yield_scale;
  static const Mold mold = make_truncated_cone(30.0, 10.0, 20.0, 128, machine);
  static const MoldDistance distance(mold);
  SimulationSettings settings;
  settings.bending_stiffness_n_mm = bending_n_mm;
  settings.max_newton_iterations = max_newton_iterations;
  settings.membrane = membrane;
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

TEST(RoundOff, MovesTheFormedConeWhenStepsStopFarFromEquilibrium)
{
  constexpr double perturbation = 1e-12;  // relative change of sigma0
  const int cap = SimulationSettings{}.max_newton_iterations;
  const ConeRun membrane = form_cone(0.0, 1.0, cap);
  const ConeRun membrane_perturbed = form_cone(0.0, 1.0 + perturbation, cap);
  const ConeRun capped = form_cone(0.0, 1.0, 50);
  const ConeRun capped_perturbed = form_cone(0.0, 1.0 + perturbation, 50);
  const ConeRun bent = form_cone(0.03, 1.0, cap);
  const ConeRun bent_perturbed = form_cone(0.03, 1.0 + perturbation, cap);
  const double membrane_move = max_displacement(membrane.positions, membrane_perturbed.positions);
  const double capped_move = max_displacement(capped.positions, capped_perturbed.positions);
  const double bent_move = max_displacement(bent.positions, bent_perturbed.positions);
  std::printf(
      "sigma0 x (1 + 1e-12) moves the formed cone sheet by up to %.6f mm (membrane, cap %d), %.4f mm "
      "(membrane, cap 50), %.6f mm (0.03 N mm bending)\n",
      membrane_move, cap, capped_move, bent_move);
  const double capped_residual = capped.result.vacuum.max_residual_n;
  const double membrane_residual = membrane.result.vacuum.max_residual_n;
  std::printf("worst vacuum step residual: %.3g N (cap %d), %.3g N (cap 50)\n", membrane_residual, cap,
              capped_residual);
  // With the old cap of 50 a vacuum step stops far from equilibrium, and where
  // it stops depends on round-off: this is what moved the formed wall by ~1 mm.
  EXPECT_GT(capped_move, 0.01) << "the perturbation no longer matters even for a capped run";
  EXPECT_LT(membrane_residual, 0.2 * capped_residual);
  EXPECT_LT(membrane_move, 1e-3);
  EXPECT_TRUE(bent.result.converged);
  EXPECT_LT(bent_move, 1e-3);
  EXPECT_GE(bent.result.attached_fraction, 0.99);
}

// Without compressive stress there are no wrinkles for round-off to decide:
// the same change does not move the tension-field cone, even at the old cap.
TEST(RoundOff, DoesNotMoveTheTensionFieldConeEvenAtTheOldCap)
{
  constexpr double perturbation = 1e-12;
  const ConeRun field = form_cone(0.0, 1.0, 50, MembraneModel::relaxed);
  const ConeRun field_perturbed = form_cone(0.0, 1.0 + perturbation, 50, MembraneModel::relaxed);
  const double move = max_displacement(field.positions, field_perturbed.positions);
  std::printf(
      "sigma0 x (1 + 1e-12) moves the tension-field cone by up to %.3g mm (cap 50); %d + %d Newton "
      "iterations\n",
      move, field.result.loading.newton_iterations, field.result.vacuum.newton_iterations);
  EXPECT_TRUE(field.result.converged);
  EXPECT_LT(move, 1e-6);
  EXPECT_GE(field.result.attached_fraction, 0.99);
}

}  // namespace
}  // namespace thermoform::sim
