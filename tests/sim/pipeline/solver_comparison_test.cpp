// The accuracy gate's arithmetic: regions from the reference, distances per region, thickness, attachment.
#include "pipeline/solver_comparison.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "mesh/sheet_mesher.hpp"

namespace thermoform::sim {
namespace {

FormedSheet flat_forming()
{
  FormedSheet f;
  f.sheet = make_sheet_mesh(10.0, 10.0, 2.0);
  const Eigen::Index n = f.sheet.rest_mm.rows();
  f.positions_mm = Positions3::Zero(n, 3);
  f.positions_mm.leftCols<2>() = f.sheet.rest_mm;
  f.attached_step.assign(static_cast<std::size_t>(n), 3);
  f.area_ratio = Eigen::VectorXd::Constant(f.sheet.triangles.rows(), 1.5);
  f.thickness_mm = Eigen::VectorXd::Constant(f.sheet.triangles.rows(), 0.6);
  return f;
}

TEST(SolverComparison, SplitsByTheReferenceAndMeasuresEachRegion)
{
  FormedSheet reference = flat_forming();
  // The right half stands on the model (z = 5); vertex `free_v` never attached.
  for (Eigen::Index v = 0; v < reference.positions_mm.rows(); ++v) {
    if (reference.positions_mm(v, 0) > 0.5) {
      reference.positions_mm(v, 2) = 5.0;
    }
  }
  int free_v = -1;
  for (Eigen::Index v = 0; v < reference.positions_mm.rows() && free_v < 0; ++v) {
    if (reference.sheet.clamped[static_cast<std::size_t>(v)] == 0 && reference.positions_mm(v, 0) < -0.5) {
      free_v = static_cast<int>(v);
    }
  }
  ASSERT_GE(free_v, 0);
  reference.attached_step[static_cast<std::size_t>(free_v)] = -1;
  FormedSheet tested = reference;
  tested.positions_mm.col(2).array() += 0.01;                  // every vertex 0.01 mm higher
  tested.positions_mm(free_v, 1) += 2.0;                       // the free vertex far off
  tested.thickness_mm.array() += 0.006;                        // 1 % of h0 = 0.6 mm
  tested.attached_step[static_cast<std::size_t>(free_v)] = 4;  // attached only in the tested forming
  const FormingDifference d = compare_formings(tested, reference, 0.6, 0.6);
  EXPECT_GT(d.on_model.points, 0);
  EXPECT_GT(d.on_bed.points, 0);
  EXPECT_EQ(d.webs.points, 1);
  EXPECT_NEAR(d.on_model.max_mm, 0.01, 1e-12);
  EXPECT_NEAR(d.on_bed.p99_mm, 0.01, 1e-12);
  EXPECT_NEAR(d.webs.max_mm, std::hypot(2.0, 0.01), 1e-12);
  EXPECT_NEAR(d.thickness_p99_of_h0, 0.01, 1e-9);
  EXPECT_GT(d.attached_fraction, d.reference_attached_fraction);
  EXPECT_EQ(d.attached_fraction, 1.0);
}

TEST(SolverComparison, CompressedSheetCountsAsWebEvenWhereAttached)
{
  FormedSheet reference = flat_forming();
  reference.area_ratio[0] = 0.8;
  const FormingDifference d = compare_formings(reference, reference, 0.6, 0.6);
  int corners_free = 0;
  for (int c = 0; c < 3; ++c) {
    corners_free += reference.sheet.clamped[static_cast<std::size_t>(reference.sheet.triangles(0, c))] == 0;
  }
  EXPECT_EQ(d.webs.points, corners_free);
  EXPECT_EQ(d.webs.max_mm, 0.0);
  EXPECT_EQ(d.on_model.max_mm, 0.0);
}

TEST(SolverComparison, AFoldsThicknessIsLeftOutAndItsAreaComparedInstead)
{
  // Triangles 0 and 1 are crushed to a hundredth of their area in the reference and to two
  // hundredths in the tested forming: h0 A / A' halves, 30 mm, though each fold's area moved by 1 %
  // of its rest area. Over the whole sheet the p99 would be those 30 mm.
  FormedSheet reference = flat_forming();
  FormedSheet tested = reference;
  for (Eigen::Index t = 0; t < 2; ++t) {
    reference.area_ratio[t] = 0.01;
    reference.thickness_mm[t] = 0.6 / 0.01;
    tested.area_ratio[t] = 0.02;
    tested.thickness_mm[t] = 0.6 / 0.02;
  }
  // Every stretched triangle 0.5 % of h0 thicker.
  for (Eigen::Index t = 2; t < tested.thickness_mm.size(); ++t) {
    tested.thickness_mm[t] += 0.003;
  }
  const FormingDifference d = compare_formings(tested, reference, 0.6, 0.6);
  EXPECT_NEAR(d.thickness_p99_of_h0, 0.005, 1e-9);
  EXPECT_EQ(d.folded_triangles, 2);
  EXPECT_NEAR(d.folded_area_p99, 0.01, 1e-12);
}

TEST(SolverComparison, ThePatternMovesByTheSlideOverTheStretchAndNotWithALift)
{
  // The sheet stands on the model stretched 2x in both directions; the tested forming slides 0.1 mm
  // along x, so each model point's colour comes from a sheet point 0.05 mm away in the print.
  FormedSheet reference = flat_forming();
  reference.positions_mm.leftCols<2>() = 2.0 * reference.sheet.rest_mm;
  reference.positions_mm.col(2).setConstant(5.0);
  reference.area_ratio.setConstant(4.0);
  FormedSheet slid = reference;
  slid.positions_mm.col(0).array() += 0.1;
  const FormingDifference d = compare_formings(slid, reference, 0.6, 0.6);
  ASSERT_GT(d.pattern.points, 0);
  EXPECT_EQ(d.pattern.points, d.on_model.points);
  EXPECT_NEAR(d.pattern.max_mm, 0.05, 1e-9);
  EXPECT_NEAR(d.pattern.p99_mm, 0.05, 1e-9);
  EXPECT_NEAR(d.on_model.max_mm, 0.1, 1e-12);
  // Lifted off the model by 0.01 mm, the sheet prints every colour where it did.
  FormedSheet lifted = reference;
  lifted.positions_mm.col(2).array() += 0.01;
  const FormingDifference l = compare_formings(lifted, reference, 0.6, 0.6);
  EXPECT_LT(l.pattern.max_mm, 1e-9);
  EXPECT_NEAR(l.on_model.max_mm, 0.01, 1e-12);
  // Crushed onto a line, the tested sheet has no triangle to find a rest point in: no pattern sample.
  FormedSheet crushed = reference;
  crushed.positions_mm.col(1).setZero();
  const FormingDifference c = compare_formings(crushed, reference, 0.6, 0.6);
  EXPECT_GT(c.on_model.points, 0);
  EXPECT_EQ(c.pattern.points, 0);
}

TEST(SolverComparison, TheTableHasAColumnForEveryHeader)
{
  const auto bars = [](const std::string& line) { return std::count(line.begin(), line.end(), '|'); };
  const std::string header = solver_comparison_header();
  const std::string names = header.substr(0, header.find('\n'));
  const std::string rule =
      header.substr(names.size() + 1, header.find('\n', names.size() + 1) - names.size() - 1);
  SolverComparisonRow row;
  row.case_name = "cone";
  const std::string line = solver_comparison_row(row);
  EXPECT_EQ(bars(names), 17);
  EXPECT_EQ(bars(rule), bars(names));
  EXPECT_EQ(bars(line), bars(names)) << line;
}

TEST(SolverComparison, DifferentMeshesAreRefused)
{
  const FormedSheet a = flat_forming();
  FormedSheet b = flat_forming();
  b.sheet = make_sheet_mesh(10.0, 10.0, 1.0);
  b.positions_mm = Positions3::Zero(b.sheet.rest_mm.rows(), 3);
  EXPECT_THROW((void)compare_formings(a, b, 0.6, 0.6), std::invalid_argument);
}

TEST(SolverComparison, ReferenceIsDirectTighterAndUncapped)
{
  SimulationSettings fast;
  fast.linear_solve = LinearSolve::lagged_pcg;
  const SimulationSettings ref = reference_settings(fast);
  EXPECT_EQ(ref.linear_solve, LinearSolve::direct);
  EXPECT_DOUBLE_EQ(ref.residual_relative, fast.residual_relative / 100.0);
  EXPECT_GE(ref.max_newton_iterations, 10 * fast.max_newton_iterations);
  EXPECT_EQ(ref.membrane, fast.membrane);
}

TEST(SolverComparison, VentsAreMatchedToTheNearestWithTheirPocketVolumes)
{
  const std::vector<VentPoint> reference{{Eigen::Vector3d(0, 0, 5), 10.0}, {Eigen::Vector3d(20, 0, 5), 4.0}};
  const std::vector<VentPoint> tested{{Eigen::Vector3d(20.3, 0.4, 5), 4.2},
                                      {Eigen::Vector3d(0, 0.1, 5), 10.0}};
  const VentDifference d = compare_vents(tested, reference);
  EXPECT_EQ(d.vents, 2);
  EXPECT_EQ(d.reference_vents, 2);
  EXPECT_NEAR(d.max_moved_mm, 0.5, 1e-12);
  EXPECT_NEAR(d.max_volume_relative, 0.05, 1e-12);
  const VentDifference none = compare_vents({}, reference);
  EXPECT_TRUE(std::isinf(none.max_moved_mm));
  EXPECT_TRUE(std::isinf(none.max_volume_relative));
  const VentDifference both_empty = compare_vents({}, {});
  EXPECT_EQ(both_empty.max_moved_mm, 0.0);
}

TEST(SolverComparison, ReferenceFollowsTheDefaultLoadingPath)
{
  SimulationSettings coarse;
  coarse.loading_step_mm = 4.0;
  coarse.pressure_ramp_steps = 8;
  const SimulationSettings ref = reference_settings(coarse);
  EXPECT_DOUBLE_EQ(ref.loading_step_mm, SimulationSettings{}.loading_step_mm);
  EXPECT_EQ(ref.pressure_ramp_steps, SimulationSettings{}.pressure_ramp_steps);
}

}  // namespace
}  // namespace thermoform::sim
