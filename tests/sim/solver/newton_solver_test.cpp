// The Newton solver on problems with known answers.
#include "solver/newton_solver.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "energies/membrane_energy.hpp"
#include "energies/pressure_energy.hpp"
#include "mesh/sheet_mesher.hpp"

namespace thermoform::sim {
namespace {

struct Inflation {
  double centre_deflection_mm = 0.0;
  Positions3 x;
  NewtonStats stats;
};

// Sees every iterate and changes nothing.
class IdleHook : public IterateHook {
 public:
  bool after_iterate(const Positions3& /*previous*/, Positions3& /*x*/, std::vector<char>& /*fixed*/) override
  {
    return false;
  }
};

// A clamped circular membrane of radius `a`, elastic only, under pressure `p`.
Inflation inflate(double radius_mm, double pressure_pa, double max_area_mm2, int threads,
                  double bulge_mm = 0.2, int solves = 1, LinearSolve linear_solve = LinearSolve::direct,
                  IterateHook* hook = nullptr)
{
  SheetMesh sheet = make_sheet_mesh(2.0 * radius_mm + 4.0, 2.0 * radius_mm + 4.0, max_area_mm2);
  for (Eigen::Index v = 0; v < sheet.rest_mm.rows(); ++v) {
    if (sheet.rest_mm.row(v).norm() >= radius_mm) {
      sheet.clamped[static_cast<std::size_t>(v)] = 1;
    }
  }
  MaterialProfile material;
  material.youngs_modulus_pa = 1.0e6;
  material.poisson_ratio = 0.3;
  material.thickness_mm = 1.0;
  MembraneEnergy membrane(sheet, material);
  PressureEnergy pressure(sheet.triangles);
  pressure.set_pressure_pa(-pressure_pa);  // push upwards, like inflation
  Positions3 x(sheet.rest_mm.rows(), 3);
  x.leftCols<2>() = sheet.rest_mm;
  x.col(2).setZero();
  int centre = 0;
  for (Eigen::Index v = 0; v < x.rows(); ++v) {
    const double r = sheet.rest_mm.row(v).norm();
    if (r < radius_mm) {
      // A small bulge gives the flat, unstressed membrane out-of-plane stiffness.
      x(v, 2) = bulge_mm * (1.0 - r * r / (radius_mm * radius_mm));
    }
    if (r < sheet.rest_mm.row(centre).norm()) {
      centre = static_cast<int>(v);
    }
  }
  std::vector<char> fixed(sheet.clamped.begin(), sheet.clamped.end());
  NewtonSettings settings;
  settings.residual_tolerance_n = 1e-10;
  settings.threads = threads;
  settings.linear_solve = linear_solve;
  NewtonSolver solver(sheet.triangles, static_cast<int>(x.rows()), settings);
  Inflation result;
  const Positions3 start = x;
  for (int s = 0; s < solves; ++s) {
    x = start;
    result.stats = solver.solve(x, fixed, {&membrane, &pressure}, {}, nullptr, hook);
  }
  result.centre_deflection_mm = x(centre, 2);
  result.x = x;
  return result;
}

TEST(NewtonSolver, HenckyFreeInflationOfAClampedCircularMembrane)
{
  const double a = 20.0;
  const double p = 50.0;  // p a / (E h) = 1e-3: small pressure, membrane regime
  const Inflation result = inflate(a, p, 0.5, 2);
  ASSERT_TRUE(result.stats.converged) << "residual " << result.stats.residual_n;
  EXPECT_LT(result.stats.iterations, 50);
  const double w0 = 0.662 * a * std::cbrt(p * 1e-6 * a / (1.0 * 1.0));
  EXPECT_NEAR(result.centre_deflection_mm / w0, 1.0, 0.05)
      << "w = " << result.centre_deflection_mm << " mm, Hencky " << w0 << " mm";
}

TEST(NewtonSolver, ThreadCountDoesNotChangeTheResult)
{
  const Inflation one = inflate(10.0, 50.0, 1.0, 1);
  const Inflation two = inflate(10.0, 50.0, 1.0, 2);
  EXPECT_EQ(one.centre_deflection_mm, two.centre_deflection_mm);
  EXPECT_EQ(one.stats.iterations, two.stats.iterations);
  EXPECT_EQ(one.stats.residual_n, two.stats.residual_n);
  EXPECT_GT(one.stats.factorization_flops, 0.0);
  EXPECT_EQ(one.stats.factorization_flops, two.stats.factorization_flops);
}

TEST(NewtonSolver, ThreadCountDoesNotChangeTheResultOnALargeSheet)
{
  // About 14k free vertices: the Hessian's scatter (from 1e5 values) then runs
  // on two threads too, as do the split factorisation and back-solve.
  const Inflation one = inflate(20.0, 50.0, 0.045, 1);
  const Inflation two = inflate(20.0, 50.0, 0.045, 2);
  ASSERT_TRUE(one.stats.converged);
  EXPECT_TRUE(one.x == two.x) << "the sheet must come out the same to the bit";
  EXPECT_EQ(one.centre_deflection_mm, two.centre_deflection_mm);
  EXPECT_EQ(one.stats.iterations, two.stats.iterations);
  EXPECT_EQ(one.stats.residual_n, two.stats.residual_n);
}

TEST(NewtonSolver, StartingTheShiftClimbWhereTheLastSolveEndedChangesNothingButTheCost)
{
  // From a flat sheet the Hessian has no out-of-plane stiffness: the first
  // iteration climbs the diagonal shift. A second solve of the same problem
  // on the same solver starts the climb at the shift the first one needed.
  const Inflation fresh = inflate(10.0, 5000.0, 1.0, 2, 0.0, 1);
  ASSERT_GT(fresh.stats.factorizations, fresh.stats.iterations + 2) << "the flat start must need a climb";
  const Inflation again = inflate(10.0, 5000.0, 1.0, 2, 0.0, 2);
  EXPECT_EQ(again.centre_deflection_mm, fresh.centre_deflection_mm);
  EXPECT_EQ(again.stats.iterations, fresh.stats.iterations);
  EXPECT_EQ(again.stats.residual_n, fresh.stats.residual_n);
  EXPECT_LT(again.stats.factorizations, fresh.stats.factorizations);
}

TEST(NewtonSolver, LaggedFactorPcgReachesTheDirectSolutionWithFewerFactorisations)
{
  const Inflation direct = inflate(20.0, 50.0, 0.5, 2);
  const Inflation pcg = inflate(20.0, 50.0, 0.5, 2, 0.2, 1, LinearSolve::lagged_pcg);
  ASSERT_TRUE(pcg.stats.converged) << "residual " << pcg.stats.residual_n;
  EXPECT_NEAR(pcg.centre_deflection_mm, direct.centre_deflection_mm, 1e-6 * direct.centre_deflection_mm);
  EXPECT_GT(pcg.stats.krylov_iterations, 0);
  EXPECT_LT(pcg.stats.factorizations, direct.stats.factorizations);
  EXPECT_LT(pcg.stats.factorizations, pcg.stats.iterations);
  EXPECT_EQ(direct.stats.krylov_iterations, 0);
  EXPECT_GE(direct.stats.back_solves, direct.stats.iterations);
}

TEST(NewtonSolver, WithoutAHookTheTakenTrialIsTheNextIteratesSystem)
{
  // A hook that changes nothing keeps the line search's trials to the energy alone; without a hook
  // the first trial of each line search is assembled whole and, taken, not assembled again.
  IdleHook idle;
  const Inflation hooked = inflate(20.0, 50.0, 0.5, 2, 0.2, 1, LinearSolve::direct, &idle);
  const Inflation plain = inflate(20.0, 50.0, 0.5, 2);
  ASSERT_TRUE(plain.stats.converged) << "residual " << plain.stats.residual_n;
  EXPECT_TRUE(plain.x == hooked.x) << "the same iterates, bit for bit";
  EXPECT_EQ(plain.stats.iterations, hooked.stats.iterations);
  EXPECT_EQ(plain.stats.factorizations, hooked.stats.factorizations);
  EXPECT_EQ(plain.stats.residual_n, hooked.stats.residual_n);
  // With the hook: one assembly per iterate, the converged one included, and at least one energy
  // evaluation per step taken.
  EXPECT_EQ(hooked.stats.assemblies, hooked.stats.iterations + 1);
  EXPECT_GE(hooked.stats.energy_evaluations, hooked.stats.iterations);
  // Without: each step's first trial moves from the energy evaluations to the assemblies, and an
  // iterate is assembled again only after its whole trial was cut, at most once per cut.
  EXPECT_EQ(plain.stats.energy_evaluations, hooked.stats.energy_evaluations - hooked.stats.iterations);
  EXPECT_GE(plain.stats.assemblies, hooked.stats.assemblies);
  EXPECT_LE(plain.stats.assemblies - hooked.stats.assemblies, plain.stats.energy_evaluations);
}

}  // namespace
}  // namespace thermoform::sim
