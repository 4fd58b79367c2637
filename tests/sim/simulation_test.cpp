// The forming simulation against analytic molds.
#include "thermoform/sim/simulation.hpp"

#include <chrono>
#include <cmath>

#include <gtest/gtest.h>

#include "thermoform/sim/sheet_mesher.hpp"

#include "support/analytic_targets.hpp"

namespace thermoform::sim {
namespace {

SimulationResult run_cone(double max_area_mm2, MoldSurface surface = MoldSurface::smooth)
{
  testing::TruncatedConeTarget cone;
  MaterialProfile material;
  material.surface = surface;
  MachineProfile machine;
  Simulation sim(make_sheet_mesh(machine.working_area_x_mm, machine.working_area_y_mm, max_area_mm2), cone,
                 material, machine);
  return sim.run();
}

TEST(Simulation, CoarseConeForms)
{
  const auto t0 = std::chrono::steady_clock::now();
  const SimulationResult r = run_cone(2.4);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("loading steps %d it %d fact %d res %g conv %d %.3fs q %lld\n", r.loading.steps,
              r.loading.newton_iterations, r.loading.factorizations, r.loading.max_residual_n,
              r.loading.converged, r.loading.seconds, r.loading.distance_queries);
  std::printf("vacuum steps %d it %d fact %d res %g conv %d %.3fs q %lld\n", r.vacuum.steps,
              r.vacuum.newton_iterations, r.vacuum.factorizations, r.vacuum.max_residual_n,
              r.vacuum.converged, r.vacuum.seconds, r.vacuum.distance_queries);
  std::printf("attached %.4f max area %.3f min h %.3f fallbacks %d total %.3fs\n", r.attached_fraction,
              r.max_area_ratio, r.min_thickness_mm, r.area_preserving_fallbacks, seconds);
  for (const auto& w : r.warnings) {
    std::printf("warning: %s\n", w.c_str());
  }
  EXPECT_GT(r.attached_fraction, 0.9);
}

}  // namespace
}  // namespace thermoform::sim
