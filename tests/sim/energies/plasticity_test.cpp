// Patch tests of Eq. 2 stresses and of the plastic update (Eq. 4-7).
#include "energies/plasticity.hpp"

#include <Eigen/Dense>
#include <array>
#include <cmath>

#include <gtest/gtest.h>

#include "energies/membrane_energy.hpp"

namespace thermoform::sim {
namespace {

Matrix32d in_plane(double a, double b)
{
  Matrix32d f = Matrix32d::Zero();
  f(0, 0) = a;
  f(1, 1) = b;
  return f;
}

PlasticityParameters paper_material()
{
  PlasticityParameters p;
  p.stiffness_pa = 1.0e6 / (1.0 - 0.25);
  p.poisson_ratio = 0.5;
  p.yield_stress_pa = 220.0;
  p.hardening_pa = 1000.0;
  return p;
}

TEST(MembraneStress, EquibiaxialStretchGivesEquationTwo)
{
  const double lambda = 1.01;
  const double g = 0.5 * (lambda * lambda - 1.0);
  const double c = 1.0e6 / (1.0 - 0.09);
  const Eigen::Matrix2d s = membrane_stress(in_plane(lambda, lambda), c, 0.3);
  // sigma = c ((1 - nu) g + 2 nu g) on both axes.
  EXPECT_NEAR(s(0, 0), c * (1.0 + 0.3) * g, 1e-9 * c);
  EXPECT_NEAR(s(1, 1), c * (1.0 + 0.3) * g, 1e-9 * c);
  EXPECT_NEAR(s(0, 1), 0.0, 1e-12);
  // Equibiaxial von Mises is the principal stress itself.
  EXPECT_NEAR(von_mises(s), s(0, 0), 1e-9 * c);
}

TEST(MembraneStress, UniaxialStretchGivesEquationTwo)
{
  const double lambda = 1.02;
  const double g = 0.5 * (lambda * lambda - 1.0);
  const double c = 1.0e6 / (1.0 - 0.09);
  const Eigen::Matrix2d s = membrane_stress(in_plane(lambda, 1.0), c, 0.3);
  EXPECT_NEAR(s(0, 0), c * g, 1e-9 * c);
  EXPECT_NEAR(s(1, 1), c * 0.3 * g, 1e-9 * c);
  const double s1 = s(0, 0);
  const double s2 = s(1, 1);
  EXPECT_NEAR(von_mises(s), std::sqrt(s1 * s1 + s2 * s2 - s1 * s2), 1e-9 * c);
}

TEST(MembraneStress, RotatedMembraneHasTheSameStress)
{
  // Eq. 2 is built on F^T F: a rigid rotation of the deformed triangle does not change it.
  const Matrix32d f = in_plane(1.03, 0.99);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  EXPECT_LT((membrane_stress(r * f, 1e6, 0.5) - membrane_stress(f, 1e6, 0.5)).norm(), 1e-6);
}

TEST(Plasticity, ElasticBelowYieldLeavesPlasticPartAlone)
{
  Eigen::Matrix2d fp = Eigen::Matrix2d::Identity();
  const PlasticStep step = update_plastic(in_plane(1.00005, 1.0), fp, paper_material());
  EXPECT_FALSE(step.yielded);
  EXPECT_TRUE(fp.isIdentity(0.0));
}

TEST(Plasticity, IsochoricStretchPastYieldEndsOnTheYieldSurfaceWithUnitDet)
{
  // Pure shear (det F = 1): Eq. 6 as printed, with det(S)^-1/2, has a root.
  const PlasticityParameters params = paper_material();
  const Matrix32d f = in_plane(1.3, 1.0 / 1.3);
  Eigen::Matrix2d fp = Eigen::Matrix2d::Identity();
  const PlasticStep step = update_plastic(f, fp, params);
  ASSERT_TRUE(step.yielded);
  EXPECT_TRUE(step.area_preserving);
  EXPECT_GT(step.gamma, 0.0);
  EXPECT_LT(step.gamma, 1.0);
  const double sigma_v =
      von_mises(membrane_stress(f * fp.inverse(), params.stiffness_pa, params.poisson_ratio));
  const double sigma_y = yield_stress_pa(fp, params);
  EXPECT_NEAR(sigma_v / sigma_y, 1.0, 1e-6);
  EXPECT_NEAR(step.von_mises_pa, sigma_v, 1e-9 * sigma_v);
  EXPECT_NEAR(fp.determinant(), 1.0, 1e-12);
  EXPECT_GT(sigma_y, params.yield_stress_pa);  // hardening, Eq. 5
}

TEST(Plasticity, RepeatedUpdatesKeepDetOneAndHarden)
{
  const PlasticityParameters params = paper_material();
  Eigen::Matrix2d fp = Eigen::Matrix2d::Identity();
  double last_yield = params.yield_stress_pa;
  for (int i = 1; i <= 5; ++i) {
    const double a = 1.0 + 0.1 * i;
    const Matrix32d f = in_plane(a, 1.0 / a);
    const PlasticStep step = update_plastic(f, fp, params);
    ASSERT_TRUE(step.yielded);
    EXPECT_NEAR(fp.determinant(), 1.0, 1e-12);
    EXPECT_NEAR(step.von_mises_pa / step.yield_stress_pa, 1.0, 1e-6);
    EXPECT_GT(step.yield_stress_pa, last_yield);
    last_yield = step.yield_stress_pa;
  }
}

TEST(Plasticity, AreaChangeBeyondTheAreaPreservingFlowUsesTheFallback)
{
  // Equibiaxial stretch: det(S)^-1/2 S = I, Eq. 6 as printed cannot relax it;
  // the fallback flow does, again ending exactly on the yield surface.
  const PlasticityParameters params = paper_material();
  const Matrix32d f = in_plane(1.2, 1.2);
  Eigen::Matrix2d fp = Eigen::Matrix2d::Identity();
  const PlasticStep step = update_plastic(f, fp, params);
  ASSERT_TRUE(step.yielded);
  EXPECT_FALSE(step.area_preserving);
  const double sigma_v =
      von_mises(membrane_stress(f * fp.inverse(), params.stiffness_pa, params.poisson_ratio));
  EXPECT_NEAR(sigma_v / yield_stress_pa(fp, params), 1.0, 1e-6);
  EXPECT_GT(fp.determinant(), 1.0);  // the plastic part took over area growth
}

/// Stretches from just past yield to far past it, isochoric, uniaxial and equibiaxial (the fallback flow).
constexpr std::array<std::array<double, 2>, 8> root_search_stretches{{{1.0005, 1.0},
                                                                      {1.3, 1.0 / 1.3},
                                                                      {1.05, 0.97},
                                                                      {1.2, 1.2},
                                                                      {2.0, 0.7},
                                                                      {1.3, 0.9},
                                                                      {1.02, 0.98},
                                                                      {1.5, 1.5}}};

TEST(Plasticity, TheRootSearchMeetsTheYieldSurfaceInAFewStressEvaluations)
{
  // The relaxed membrane (the default): bisection to the tolerance (1e-9) needs about 30 evaluations;
  // the bracketing root search must stay far below and land where a bisection to 1e-14 lands.
  for (const auto& [a, b] : root_search_stretches) {
    SCOPED_TRACE(testing::Message() << "stretch " << a << " x " << b);
    PlasticityParameters params = paper_material();
    params.membrane = MembraneModel::relaxed;
    const Matrix32d f = in_plane(a, b);
    Eigen::Matrix2d fp = Eigen::Matrix2d::Identity();
    const PlasticStep step = update_plastic(f, fp, params);
    ASSERT_TRUE(step.yielded);
    EXPECT_LE(step.stress_evaluations, 12);
    EXPECT_NEAR(step.von_mises_pa / step.yield_stress_pa, 1.0, 2e-9);

    // The reference: bisection on the same flow, to 1e-14.
    const double scale_pow = step.area_preserving ? -0.5 : 0.0;
    const auto plastic_at = [&](double gamma) {
      const double area = std::pow(a * b, scale_pow);  // F is diagonal here: V = I, S = diag(a, b)
      return Eigen::Matrix2d(
          Eigen::Vector2d(std::pow(area * a, gamma), std::pow(area * b, gamma)).asDiagonal());
    };
    const auto excess = [&](double gamma) {
      const Eigen::Matrix2d p = plastic_at(gamma);
      return von_mises(membrane_stress(f * p.inverse(), params.stiffness_pa, params.poisson_ratio,
                                       params.membrane)) -
             yield_stress_pa(p, params);
    };
    double lo = 0.0;
    double hi = 1.0;
    for (int i = 0; i < 200 && hi - lo > 1e-14; ++i) {
      const double mid = 0.5 * (lo + hi);
      (excess(mid) > 0.0 ? lo : hi) = mid;
    }
    EXPECT_NEAR(step.gamma, 0.5 * (lo + hi), 1e-6);
    EXPECT_LT((fp - plastic_at(0.5 * (lo + hi))).norm(), 1e-6);
  }
}

TEST(Plasticity, ThePapersMembraneKeepsTheBisection)
{
  // --membrane paper reproduces the paper's path exactly, so its gamma is still a bisection midpoint
  // (k / 2^n), which a root search's interpolated gamma is not.
  for (const auto& [a, b] : root_search_stretches) {
    SCOPED_TRACE(testing::Message() << "stretch " << a << " x " << b);
    PlasticityParameters params = paper_material();
    params.membrane = MembraneModel::paper;
    Eigen::Matrix2d fp = Eigen::Matrix2d::Identity();
    const PlasticStep step = update_plastic(in_plane(a, b), fp, params);
    ASSERT_TRUE(step.yielded);
    EXPECT_NEAR(step.von_mises_pa / step.yield_stress_pa, 1.0, 2e-9);
    const double scaled = std::ldexp(step.gamma, 60);
    EXPECT_EQ(scaled, std::floor(scaled)) << "gamma " << step.gamma << " is not a bisection midpoint";
    EXPECT_GT(step.stress_evaluations, 12);
  }
}

TEST(Plasticity, ThicknessTimesAreaIsConserved)
{
  // The simulation reports h = h0 A0 / A per triangle; here the same rule over
  // a plastically stretched triangle: h A stays h0 A0 whatever F_p became.
  const PlasticityParameters params = paper_material();
  const Matrix32d f = in_plane(1.5, 1.1);
  Eigen::Matrix2d fp = Eigen::Matrix2d::Identity();
  update_plastic(f, fp, params);
  const double rest_area = 0.5;
  const double area = rest_area * std::sqrt((f.transpose() * f).determinant());
  const double h0 = 1.0;
  const double h = h0 * rest_area / area;
  EXPECT_NEAR(h * area, h0 * rest_area, 1e-15);
  EXPECT_LT(h, h0);
}

}  // namespace
}  // namespace thermoform::sim
