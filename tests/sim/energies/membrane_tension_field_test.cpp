// The tension-field membrane (MembraneModel::relaxed): which strain
// states are taut, wrinkled or slack, its energy against Eq. 2, finite-difference
// checks of its gradient and Hessian, a Hessian that is PSD without projection,
// and plasticity that sees no compressive stress.
#include <Eigen/Dense>
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "energies/membrane_energy.hpp"
#include "energies/plasticity.hpp"
#include "support/finite_difference.hpp"

namespace thermoform::sim {
namespace {

using testing::fd_gradient;
using testing::fd_jacobian;
using testing::relative_error;

constexpr double kStiffness = 1.3;  // Y / (1 - nu^2)
constexpr double kNu = 0.3;
constexpr double kVolume = 0.7;

// F_e with principal stretches `major` and `minor`, the major one at `angle`
// in the rest plane, embedded in 3D by a tilted orthonormal frame.
Matrix32d stretched(double major, double minor, double angle)
{
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(angle).toRotationMatrix();
  const Eigen::Matrix2d u = r * Eigen::Vector2d(major, minor).asDiagonal() * r.transpose();
  Eigen::Matrix<double, 3, 2> frame;
  frame.col(0) = Eigen::Vector3d(1.0, 0.2, 0.3).normalized();
  frame.col(1) = Eigen::Vector3d(-0.2, 1.0, 0.1);
  frame.col(1) -= frame.col(1).dot(frame.col(0)) * frame.col(0);
  frame.col(1).normalize();
  return frame * u;
}

Eigen::Matrix2d green_of(const Matrix32d& fe)
{
  return 0.5 * (fe.transpose() * fe - Eigen::Matrix2d::Identity());
}

// Corners whose F_e through `elastic_map` is `fe`, first corner at an arbitrary point.
Eigen::Matrix3d corners_for(const Matrix32d& fe, const Eigen::Matrix2d& elastic_map)
{
  const Matrix32d edges = fe * elastic_map.inverse();
  Eigen::Matrix3d corners;
  corners.col(0) = Eigen::Vector3d(0.4, -0.3, 2.0);
  corners.col(1) = corners.col(0) + edges.col(0);
  corners.col(2) = corners.col(0) + edges.col(1);
  return corners;
}

double energy(const Eigen::Matrix3d& corners, const Eigen::Matrix2d& elastic_map, MembraneModel model)
{
  Vector9d g;
  Matrix9d h;
  return membrane_triangle(corners, elastic_map, kVolume, kStiffness, kNu, Derivatives::value, false, g, h,
                           model);
}

TEST(TensionField, ClassifiesTautWrinkledAndSlackStrains)
{
  // Uniaxial tension contracts the minor direction by nu: the boundary case.
  EXPECT_EQ(tension_field(green_of(stretched(1.2, 1.05, 0.4)), kNu).state, MembraneState::taut);
  EXPECT_EQ(tension_field(green_of(stretched(1.2, 0.9, 0.4)), kNu).state, MembraneState::wrinkled);
  EXPECT_EQ(tension_field(green_of(stretched(0.95, 0.8, 0.4)), kNu).state, MembraneState::slack);
  EXPECT_EQ(tension_field(green_of(stretched(0.99, 0.7, 0.4)), kNu).state, MembraneState::slack);
  // Equibiaxial compression and the rest state carry nothing.
  EXPECT_EQ(tension_field(green_of(stretched(0.9, 0.9, 0.0)), kNu).state, MembraneState::slack);
  const TensionField wrinkled = tension_field(green_of(stretched(1.2, 0.9, 0.4)), kNu);
  EXPECT_NEAR(wrinkled.major_strain, 0.5 * (1.2 * 1.2 - 1.0), 1e-12);
  EXPECT_NEAR(wrinkled.minor_strain, 0.5 * (0.9 * 0.9 - 1.0), 1e-12);
  EXPECT_NEAR(std::abs(wrinkled.major_direction.dot(Eigen::Vector2d(std::cos(0.4), std::sin(0.4)))), 1.0,
              1e-12);
}

TEST(TensionField, AnUnstrainedSheetHasTheStiffnessOfEquationTwo)
{
  // At rest (and within round-off of it) the relaxed energy's kink is taken
  // from the taut side: the flat sheet is not slack.
  EXPECT_EQ(tension_field(Eigen::Matrix2d::Zero(), kNu).state, MembraneState::taut);
  const Eigen::Matrix2d noise = (Eigen::Matrix2d() << -3e-16, 1e-16, 1e-16, -2e-16).finished();
  EXPECT_EQ(tension_field(noise, kNu).state, MembraneState::taut);
  EXPECT_EQ(tension_field(-1e-6 * Eigen::Matrix2d::Identity(), kNu).state, MembraneState::slack);
  const Eigen::Matrix2d map = (Eigen::Matrix2d() << 1.1, 0.2, -0.1, 0.9).finished();
  const Eigen::Matrix3d rest = corners_for(stretched(1.0, 1.0, 0.0), map);
  Vector9d g = Vector9d::Zero();
  Matrix9d relaxed = Matrix9d::Zero();
  Matrix9d elastic = Matrix9d::Zero();
  membrane_triangle(rest, map, kVolume, kStiffness, kNu, Derivatives::hessian, false, g, relaxed,
                    MembraneModel::relaxed);
  membrane_triangle(rest, map, kVolume, kStiffness, kNu, Derivatives::hessian, false, g, elastic,
                    MembraneModel::paper);
  EXPECT_GT(relaxed.norm(), 0.0);
  EXPECT_LT((relaxed - elastic).norm(), 1e-12 * elastic.norm());
}

TEST(TensionField, EqualsEquationTwoWhereTautAndIsBelowItElsewhere)
{
  const Eigen::Matrix2d map = (Eigen::Matrix2d() << 1.1, 0.2, -0.1, 0.9).finished();
  const Eigen::Matrix3d taut = corners_for(stretched(1.2, 1.05, 0.4), map);
  EXPECT_DOUBLE_EQ(energy(taut, map, MembraneModel::relaxed), energy(taut, map, MembraneModel::paper));
  // Relaxation: wrinkling can only lower the energy; slack carries none.
  for (const auto& [major, minor] : {std::pair{1.2, 0.9}, std::pair{1.1, 0.5}, std::pair{0.9, 0.8}}) {
    const Eigen::Matrix3d c = corners_for(stretched(major, minor, 1.1), map);
    EXPECT_LT(energy(c, map, MembraneModel::relaxed), energy(c, map, MembraneModel::paper))
        << major << " " << minor;
  }
  EXPECT_EQ(energy(corners_for(stretched(0.9, 0.8, 1.1), map), map, MembraneModel::relaxed), 0.0);
  // Wrinkled: the uniaxial energy Y/2 g1^2 per unit volume, i.e. Eq. 2 at the
  // natural contraction g2 = -nu g1, the minimum of Eq. 2 over the minor strain.
  const double g1 = 0.5 * (1.2 * 1.2 - 1.0);
  const double natural_minor = std::sqrt(1.0 - 2.0 * kNu * g1);
  const double expected =
      energy(corners_for(stretched(1.2, natural_minor, 1.1), map), map, MembraneModel::paper);
  EXPECT_NEAR(energy(corners_for(stretched(1.2, 0.9, 1.1), map), map, MembraneModel::relaxed), expected,
              1e-12 * expected);
  EXPECT_NEAR(expected, kVolume * 0.5 * kStiffness * (1.0 - kNu * kNu) * g1 * g1, 1e-12 * expected);
}

TEST(TensionField, EnergyAndStressAreContinuousAcrossTheWrinkleBoundary)
{
  // g2 = -nu g1 separates taut from wrinkled; slightly on either side the
  // energy and the stress agree to first order in the distance.
  const double g1 = 0.15;
  const Eigen::Matrix2d identity = Eigen::Matrix2d::Identity();
  for (const double side : {-1.0, 1.0}) {
    const double g2 = -kNu * g1 + side * 1e-7;
    const Matrix32d fe = stretched(std::sqrt(1.0 + 2.0 * g1), std::sqrt(1.0 + 2.0 * g2), 0.7);
    const Eigen::Matrix2d relaxed = membrane_stress(fe, kStiffness, kNu, MembraneModel::relaxed);
    const Eigen::Matrix2d elastic = membrane_stress(fe, kStiffness, kNu, MembraneModel::paper);
    EXPECT_LT((relaxed - elastic).norm(), 1e-6 * elastic.norm()) << side;
    const Eigen::Matrix3d c = corners_for(fe, identity);
    EXPECT_NEAR(energy(c, identity, MembraneModel::relaxed), energy(c, identity, MembraneModel::paper), 1e-9)
        << side;
  }
}

void check_derivatives(const Matrix32d& fe, const Eigen::Matrix2d& map)
{
  const Eigen::Matrix3d corners = corners_for(fe, map);
  const auto value = [&](const Eigen::VectorXd& x) {
    return energy(Eigen::Map<const Eigen::Matrix3d>(x.data()), map, MembraneModel::relaxed);
  };
  const auto gradient = [&](const Eigen::VectorXd& x) {
    Vector9d g = Vector9d::Zero();
    Matrix9d h;
    membrane_triangle(Eigen::Map<const Eigen::Matrix3d>(x.data()), map, kVolume, kStiffness, kNu,
                      Derivatives::gradient, false, g, h, MembraneModel::relaxed);
    return Eigen::VectorXd(g);
  };
  const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(corners.data(), 9);
  Vector9d g = Vector9d::Zero();
  Matrix9d h = Matrix9d::Zero();
  membrane_triangle(corners, map, kVolume, kStiffness, kNu, Derivatives::hessian, false, g, h,
                    MembraneModel::relaxed);
  EXPECT_LT(relative_error(g, fd_gradient(value, x, 1e-6)), 1e-6);
  EXPECT_LT(relative_error(h, fd_jacobian(gradient, x, 1e-6)), 1e-6);
  EXPECT_LT((h - h.transpose()).cwiseAbs().maxCoeff(), 1e-12 * (h.cwiseAbs().maxCoeff() + 1e-300));
  // PSD as it is: the relaxed energy is convex where wrinkled, and taut means
  // both principal stresses are tensile.
  const Eigen::SelfAdjointEigenSolver<Matrix9d> eigen(h);
  EXPECT_GT(eigen.eigenvalues().minCoeff(), -1e-10 * (h.norm() + 1e-300));
  // Asking for the projection changes nothing.
  Matrix9d projected = Matrix9d::Zero();
  Vector9d unused = Vector9d::Zero();
  membrane_triangle(corners, map, kVolume, kStiffness, kNu, Derivatives::hessian, true, unused, projected,
                    MembraneModel::relaxed);
  EXPECT_EQ(projected, h);
}

TEST(TensionField, WrinkledGradientAndHessianMatchFiniteDifferences)
{
  const Eigen::Matrix2d map = (Eigen::Matrix2d() << 1.1, 0.2, -0.1, 0.9).finished();
  check_derivatives(stretched(1.2, 0.9, 0.4), map);
  check_derivatives(stretched(1.05, 0.6, 2.0), Eigen::Matrix2d::Identity());
  // Close to the taut boundary, major direction along a rest axis.
  check_derivatives(stretched(1.1, std::sqrt(1.0 - 2.0 * kNu * 0.105) - 0.01, 0.0), map);
}

TEST(TensionField, TautAndSlackGradientAndHessianMatchFiniteDifferences)
{
  const Eigen::Matrix2d map = (Eigen::Matrix2d() << 1.1, 0.2, -0.1, 0.9).finished();
  check_derivatives(stretched(1.2, 1.05, 0.4), map);
  check_derivatives(stretched(1.1, 1.1, 0.0), Eigen::Matrix2d::Identity());
  check_derivatives(stretched(0.9, 0.7, 0.3), map);  // slack: everything zero
}

// Where taut the relaxed energy is Eq. 2, and its closed-form Hessian must be the
// matrix Eq. 2's general assembly through d^2 psi / dF^2 gives, to round-off.
TEST(TensionField, ClosedFormHessianEqualsTheGeneralAssemblyWhereTaut)
{
  const Eigen::Matrix2d map = (Eigen::Matrix2d() << 1.1, 0.2, -0.1, 0.9).finished();
  for (const Matrix32d& fe :
       {stretched(1.2, 1.05, 0.4), stretched(1.1, 1.1, 0.0), stretched(1.3, 1.2, 2.5)}) {
    const Eigen::Matrix3d corners = corners_for(fe, map);
    ASSERT_EQ(tension_field(green_of(fe), kNu).state, MembraneState::taut);
    Vector9d g_relaxed = Vector9d::Zero();
    Vector9d g_paper = Vector9d::Zero();
    Matrix9d h_relaxed = Matrix9d::Zero();
    Matrix9d h_paper = Matrix9d::Zero();
    membrane_triangle(corners, map, kVolume, kStiffness, kNu, Derivatives::hessian, false, g_relaxed,
                      h_relaxed, MembraneModel::relaxed);
    membrane_triangle(corners, map, kVolume, kStiffness, kNu, Derivatives::hessian, false, g_paper, h_paper,
                      MembraneModel::paper);
    EXPECT_EQ(g_relaxed, g_paper);
    EXPECT_LT((h_relaxed - h_paper).cwiseAbs().maxCoeff(), 1e-13 * h_paper.cwiseAbs().maxCoeff());
    EXPECT_LE((h_relaxed - h_relaxed.transpose()).cwiseAbs().maxCoeff(),
              4e-16 * h_relaxed.cwiseAbs().maxCoeff());
  }
}

TEST(TensionField, StressIsUniaxialAlongTheMajorDirectionWhenWrinkled)
{
  const double angle = 0.9;
  const Matrix32d fe = stretched(1.3, 0.8, angle);
  const Eigen::Matrix2d s = membrane_stress(fe, kStiffness, kNu, MembraneModel::relaxed);
  const Eigen::Vector2d u1(std::cos(angle), std::sin(angle));
  const Eigen::Vector2d u2(-u1.y(), u1.x());
  const double g1 = 0.5 * (1.3 * 1.3 - 1.0);
  EXPECT_NEAR(u1.dot(s * u1), kStiffness * (1.0 - kNu * kNu) * g1, 1e-12);
  EXPECT_NEAR(u2.dot(s * u2), 0.0, 1e-12);
  EXPECT_NEAR(u1.dot(s * u2), 0.0, 1e-12);
  // Eq. 2 would put a compressive stress across.
  const Eigen::Matrix2d elastic = membrane_stress(fe, kStiffness, kNu, MembraneModel::paper);
  EXPECT_LT(u2.dot(elastic * u2), 0.0);
}

TEST(TensionField, ACompressedTriangleDoesNotYield)
{
  // 20 % equibiaxial compression: Eq. 2 puts it far past yield, the tension
  // field leaves it slack (wrinkled below the mesh scale) and F_p unchanged.
  PlasticityParameters elastic;
  PlasticityParameters relaxed;
  relaxed.membrane = MembraneModel::relaxed;
  const Matrix32d fe = stretched(0.8, 0.8, 0.0);
  Eigen::Matrix2d fp_elastic = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d fp_relaxed = Eigen::Matrix2d::Identity();
  EXPECT_TRUE(update_plastic(fe, fp_elastic, elastic).yielded);
  EXPECT_FALSE(update_plastic(fe, fp_relaxed, relaxed).yielded);
  EXPECT_EQ(fp_relaxed, Eigen::Matrix2d::Identity());
  // Stretched along one direction, compressed across: yields, to sigma_v = sigma_y
  // of the uniaxial stress.
  const Matrix32d pulled = stretched(1.01, 0.95, 0.3);
  Eigen::Matrix2d fp = Eigen::Matrix2d::Identity();
  const PlasticStep step = update_plastic(pulled, fp, relaxed);
  ASSERT_TRUE(step.yielded);
  const double after = von_mises(membrane_stress(pulled * fp.inverse(), relaxed.stiffness_pa,
                                                 relaxed.poisson_ratio, MembraneModel::relaxed));
  EXPECT_NEAR(after, yield_stress_pa(fp, relaxed), 1e-6 * yield_stress_pa(fp, relaxed));
}

// The residual stiffness r keeps r of Eq. 2 where the tension field relaxes it.
constexpr double kResidual = 0.01;

double residual_energy(const Eigen::Matrix3d& corners, const Eigen::Matrix2d& elastic_map, double residual)
{
  Vector9d g;
  Matrix9d h;
  return membrane_triangle(corners, elastic_map, kVolume, kStiffness, kNu, Derivatives::value, false, g, h,
                           MembraneModel::relaxed, residual);
}

TEST(ResidualStiffness, KeepsItsShareOfEquationTwoWhereWrinkledOrSlackAndChangesNothingWhereTaut)
{
  const Eigen::Matrix2d map = (Eigen::Matrix2d() << 1.1, 0.2, -0.1, 0.9).finished();
  for (const Matrix32d& fe :
       {stretched(1.2, 0.9, 0.4), stretched(0.9, 0.7, 0.3), stretched(0.95, 0.95, 1.0)}) {
    ASSERT_NE(tension_field(green_of(fe), kNu).state, MembraneState::taut);
    const Eigen::Matrix3d c = corners_for(fe, map);
    const double relaxed = energy(c, map, MembraneModel::relaxed);
    const double paper = energy(c, map, MembraneModel::paper);
    EXPECT_GT(paper, relaxed);
    EXPECT_NEAR(residual_energy(c, map, kResidual), (1.0 - kResidual) * relaxed + kResidual * paper,
                1e-12 * paper);
    const Eigen::Matrix2d expected =
        (1.0 - kResidual) * membrane_stress(fe, kStiffness, kNu, MembraneModel::relaxed) +
        kResidual * membrane_stress(fe, kStiffness, kNu, MembraneModel::paper);
    EXPECT_LT((membrane_stress(fe, kStiffness, kNu, MembraneModel::relaxed, kResidual) - expected).norm(),
              1e-14 * expected.norm());
  }
  // Taut: Eq. 2 itself, bit for bit, whatever the residual.
  const Matrix32d taut = stretched(1.2, 1.05, 0.4);
  const Eigen::Matrix3d c = corners_for(taut, map);
  EXPECT_EQ(residual_energy(c, map, kResidual), energy(c, map, MembraneModel::relaxed));
  EXPECT_EQ(membrane_stress(taut, kStiffness, kNu, MembraneModel::relaxed, kResidual),
            membrane_stress(taut, kStiffness, kNu, MembraneModel::relaxed));
  // Eq. 2 itself takes no residual.
  EXPECT_EQ(membrane_stress(stretched(0.9, 0.7, 0.3), kStiffness, kNu, MembraneModel::paper, kResidual),
            membrane_stress(stretched(0.9, 0.7, 0.3), kStiffness, kNu, MembraneModel::paper));
}

TEST(ResidualStiffness, EnergyAndStressAreContinuousWhereTheSheetGoesSlack)
{
  // g1 = 0 separates wrinkled from slack: there the relaxed part vanishes on both sides.
  const Eigen::Matrix2d identity = Eigen::Matrix2d::Identity();
  const double g2 = -0.1;
  double energies[2];
  Eigen::Matrix2d stresses[2];
  for (int side = 0; side < 2; ++side) {
    const double g1 = side == 0 ? -1e-8 : 1e-8;
    const Matrix32d fe = stretched(std::sqrt(1.0 + 2.0 * g1), std::sqrt(1.0 + 2.0 * g2), 0.5);
    ASSERT_EQ(tension_field(green_of(fe), kNu).state,
              side == 0 ? MembraneState::slack : MembraneState::wrinkled);
    energies[side] = residual_energy(corners_for(fe, identity), identity, kResidual);
    stresses[side] = membrane_stress(fe, kStiffness, kNu, MembraneModel::relaxed, kResidual);
  }
  EXPECT_GT(energies[0], 0.0) << "a slack triangle keeps its residual share";
  EXPECT_NEAR(energies[0], energies[1], 1e-6 * energies[0]);
  // Apart by what the 2e-8 change of g1 itself makes, not by a jump.
  EXPECT_LT((stresses[0] - stresses[1]).norm(), 10.0 * kStiffness * 2e-8);
  EXPECT_GT(stresses[0].norm(), 1e3 * kStiffness * 2e-8);
}

void check_residual_derivatives(const Matrix32d& fe, const Eigen::Matrix2d& map)
{
  const Eigen::Matrix3d corners = corners_for(fe, map);
  const auto value = [&](const Eigen::VectorXd& x) {
    return residual_energy(Eigen::Map<const Eigen::Matrix3d>(x.data()), map, kResidual);
  };
  const auto gradient = [&](const Eigen::VectorXd& x) {
    Vector9d g = Vector9d::Zero();
    Matrix9d h;
    membrane_triangle(Eigen::Map<const Eigen::Matrix3d>(x.data()), map, kVolume, kStiffness, kNu,
                      Derivatives::gradient, false, g, h, MembraneModel::relaxed, kResidual);
    return Eigen::VectorXd(g);
  };
  const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(corners.data(), 9);
  Vector9d g = Vector9d::Zero();
  Matrix9d h = Matrix9d::Zero();
  membrane_triangle(corners, map, kVolume, kStiffness, kNu, Derivatives::hessian, false, g, h,
                    MembraneModel::relaxed, kResidual);
  EXPECT_LT(relative_error(g, fd_gradient(value, x, 1e-6)), 1e-6);
  EXPECT_LT(relative_error(h, fd_jacobian(gradient, x, 1e-6)), 1e-6);
  // Eq. 2's share is compressive here, so the exact Hessian is indefinite, and the projected one is not.
  EXPECT_LT(Eigen::SelfAdjointEigenSolver<Matrix9d>(h).eigenvalues().minCoeff(), -1e-10 * h.norm());
  Matrix9d projected = Matrix9d::Zero();
  Vector9d unused = Vector9d::Zero();
  membrane_triangle(corners, map, kVolume, kStiffness, kNu, Derivatives::hessian, true, unused, projected,
                    MembraneModel::relaxed, kResidual);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix9d>(projected).eigenvalues().minCoeff(),
            -1e-10 * projected.norm());
}

TEST(ResidualStiffness, WrinkledAndSlackGradientAndHessianMatchFiniteDifferences)
{
  const Eigen::Matrix2d map = (Eigen::Matrix2d() << 1.1, 0.2, -0.1, 0.9).finished();
  check_residual_derivatives(stretched(1.2, 0.9, 0.4), map);                           // wrinkled
  check_residual_derivatives(stretched(1.05, 0.6, 2.0), Eigen::Matrix2d::Identity());  // wrinkled
  check_residual_derivatives(stretched(0.9, 0.7, 0.3), map);                           // slack
}

}  // namespace
}  // namespace thermoform::sim
