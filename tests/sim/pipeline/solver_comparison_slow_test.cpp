// The accuracy gate on the small cases: the default solver against the tight reference
// (direct solve every iteration, tolerance 100 times tighter, an uncapped Newton).
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include "thermoform/sim/bench.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "support/mold_test_meshes.hpp"

namespace thermoform::sim {
namespace {

void expect_within_the_gate(const SolverComparisonRow& row)
{
  SCOPED_TRACE(row.case_name);
  std::printf("%s", solver_comparison_row(row).c_str());
  const FormingDifference& d = row.difference;
  EXPECT_TRUE(row.converged);
  EXPECT_TRUE(row.reference_converged);
  ASSERT_GT(d.on_model.points, 0);
  // A 300 dpi pixel is 0.085 mm.
  EXPECT_LE(d.on_model.p99_mm, 0.02);
  EXPECT_LE(d.on_model.max_mm, 0.1);
  // The print: the same bounds on how far each model point's colour moves in the pattern.
  EXPECT_LE(d.pattern.p99_mm, 0.02);
  EXPECT_LE(d.pattern.max_mm, 0.1);
  EXPECT_LE(d.thickness_p99_of_h0, 0.005);
  EXPECT_NEAR(d.attached_fraction, d.reference_attached_fraction, 0.001);
  // The same vents within 1 mm, their pockets' volumes within 1 %.
  EXPECT_EQ(row.vents.vents, row.vents.reference_vents);
  EXPECT_LE(row.vents.max_moved_mm, 1.0);
  EXPECT_LE(row.vents.max_volume_relative, 0.01);
}

TEST(SolverAccuracy, DefaultSolverMatchesTheTightReferenceOnTheSmallConeTheDentBlockAndTheTile)
{
  const auto rows = run_solver_comparison({2500}, default_config_dir());
  ASSERT_EQ(rows.size(), 3u);
  for (const SolverComparisonRow& row : rows) {
    expect_within_the_gate(row);
  }
  EXPECT_EQ(rows[0].vents.reference_vents, 0) << "a convex cone needs no vent";
  EXPECT_EQ(rows[1].vents.reference_vents, 1) << "the one dent gets one vent";
}

TEST(SolverAccuracy, LaggedFactorPcgMatchesTheTightReferenceOnTheSmallCone)
{
  SimulationSettings settings;
  settings.linear_solve = LinearSolve::lagged_pcg;
  const auto rows = run_solver_comparison({2500}, default_config_dir(), {}, settings, false);
  ASSERT_EQ(rows.size(), 1u);
  expect_within_the_gate(rows.front());
}

// The default mesh's size. With the residual stiffness the fast and tight solves fold the webs alike:
// measured on model 0.0095 / 0.0056 mm, thickness p99 0.18 % of h0, every vertex attached in both.
TEST(SolverAccuracy, DefaultSolverMatchesTheTightReferenceOnTheTenThousandTriangleCone)
{
  const auto rows = run_solver_comparison({10000}, default_config_dir(), {}, SimulationSettings{}, false);
  ASSERT_EQ(rows.size(), 1u);
  expect_within_the_gate(rows.front());
  EXPECT_EQ(rows.front().vents.reference_vents, 0) << "a convex cone needs no vent";
}

// Four times the default mesh: measured on model 0.022 / 0.011 mm, thickness p99 0.48 % of h0 where the
// sheet is stretched, 1232 folded triangles whose area moved by 8.8 % of their rest area (p99).
TEST(SolverAccuracy, DefaultSolverMatchesTheTightReferenceOnTheFortyThousandTriangleCone)
{
  const auto rows = run_solver_comparison({40000}, default_config_dir(), {}, SimulationSettings{}, false);
  ASSERT_EQ(rows.size(), 1u);
  expect_within_the_gate(rows.front());
  EXPECT_EQ(rows.front().vents.reference_vents, 0) << "a convex cone needs no vent";
}

// The cone.stl, and box.stl beside it, at the plan's default mesh (6050 triangles each).
TEST(SolverAccuracy, DefaultSolverMatchesTheTightReferenceOnTheSharedConeAndBox)
{
  namespace fs = std::filesystem;
  const fs::path meshes = test_meshes::shared_meshes_dir();
  const std::vector<fs::path> models{meshes / "cone.stl", meshes / "box.stl"};
  for (const fs::path& model : models) {
    SKIP_WITHOUT_SHARED_FILE(model);
  }
  const auto rows = run_solver_comparison({}, default_config_dir(), {}, SimulationSettings{}, false, models);
  ASSERT_EQ(rows.size(), 2u);
  for (const SolverComparisonRow& row : rows) {
    expect_within_the_gate(row);
  }
  EXPECT_EQ(rows[0].vents.reference_vents, 0) << "cone.stl is convex";
}

}  // namespace
}  // namespace thermoform::sim
