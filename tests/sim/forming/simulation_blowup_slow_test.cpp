// The 10k-triangle bench cone used to end with a sheet region 3 m above the
// machine: inside a pocket at the cone's foot a few triangles inverted, the
// pressure pushed them outward and the plastic update let them grow every
// hold step. The hold now stops when a region takes off (docs/sim.md).
#include <cstdio>

#include <gtest/gtest.h>

#include "thermoform/sim/bench.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "distance/mold_distance.hpp"
#include "forming/simulation.hpp"
#include "mesh/mold_shapes.hpp"
#include "mesh/sheet_mesher.hpp"

namespace thermoform::sim {
namespace {

TEST(VacuumHold, NoSheetRegionLeavesTheMachineOnTheTenThousandTriangleCone)
{
  const auto config = default_config_dir();
  const MaterialProfile material = resolve_material("pe-1mm", config);
  const MachineProfile machine = resolve_machine("paper-former", config);
  const Mold cone = make_truncated_cone(30.0, 10.0, 20.0, 128, machine);
  const MoldDistance distance(cone);
  Simulation simulation(make_sheet_mesh(machine.working_area_x_mm, machine.working_area_y_mm,
                                        bench_triangle_area_mm2(10000, machine.working_area_x_mm)),
                        distance, material, machine, SimulationSettings{});
  const SimulationResult r = simulation.run();
  for (const std::string& w : r.warnings) {
    std::printf("warning: %s\n", w.c_str());
  }
  const Positions3& x = r.formed.positions_mm;
  EXPECT_LE(x.col(0).cwiseAbs().maxCoeff(), 0.5 * machine.working_area_x_mm + 1e-6);
  EXPECT_LE(x.col(1).cwiseAbs().maxCoeff(), 0.5 * machine.working_area_y_mm + 1e-6);
  EXPECT_LE(x.col(2).maxCoeff(), machine.sheet_start_height_mm);
  EXPECT_GE(x.col(2).minCoeff(), 0.0);
  EXPECT_LT(r.max_area_ratio, 100.0) << "a triangle was stretched beyond anything forming does";
  EXPECT_GE(r.attached_fraction, 0.98);
}

}  // namespace
}  // namespace thermoform::sim
