// Finite-difference checks of every energy term's gradient and Hessian,
// including degenerate current geometry.
#include <Eigen/Dense>
#include <cmath>

#include <gtest/gtest.h>

#include "distance/distance_cache.hpp"
#include "energies/contact_energy.hpp"
#include "energies/membrane_energy.hpp"
#include "energies/pressure_energy.hpp"
#include "mesh/sheet_mesher.hpp"
#include "support/analytic_targets.hpp"
#include "support/finite_difference.hpp"

namespace thermoform::sim {
namespace {

using testing::fd_gradient;
using testing::fd_jacobian;
using testing::relative_error;

Eigen::Matrix3d corners_of(const Eigen::VectorXd& x)
{
  return Eigen::Map<const Eigen::Matrix3d>(x.data());
}

struct MembraneCase {
  Eigen::Matrix3d corners;
  Eigen::Matrix2d elastic_map;
};

void check_membrane(const MembraneCase& c)
{
  const double volume = 0.7;
  const double stiffness = 1.3;
  const double nu = 0.3;
  const auto value = [&](const Eigen::VectorXd& x) {
    Vector9d g;
    Matrix9d h;
    return membrane_triangle(corners_of(x), c.elastic_map, volume, stiffness, nu, Derivatives::value, false,
                             g, h);
  };
  const auto gradient = [&](const Eigen::VectorXd& x) {
    Vector9d g = Vector9d::Zero();
    Matrix9d h;
    membrane_triangle(corners_of(x), c.elastic_map, volume, stiffness, nu, Derivatives::gradient, false, g,
                      h);
    return Eigen::VectorXd(g);
  };
  const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(c.corners.data(), 9);
  Vector9d g = Vector9d::Zero();
  Matrix9d h = Matrix9d::Zero();
  membrane_triangle(c.corners, c.elastic_map, volume, stiffness, nu, Derivatives::hessian, false, g, h);
  EXPECT_LT(relative_error(g, fd_gradient(value, x, 1e-6)), 1e-6);
  EXPECT_LT(relative_error(h, fd_jacobian(gradient, x, 1e-6)), 1e-6);
  EXPECT_LT((h - h.transpose()).cwiseAbs().maxCoeff(), 1e-12 * h.cwiseAbs().maxCoeff());
  // The projected Hessian is PSD and equals the exact one where that is PSD.
  Matrix9d projected = Matrix9d::Zero();
  Vector9d unused = Vector9d::Zero();
  membrane_triangle(c.corners, c.elastic_map, volume, stiffness, nu, Derivatives::hessian, true, unused,
                    projected);
  const Eigen::SelfAdjointEigenSolver<Matrix9d> eigen(projected);
  EXPECT_GT(eigen.eigenvalues().minCoeff(), -1e-10 * h.norm());
  // The element projects through a 6x6 system: the result must be the nearest
  // PSD matrix to the exact Hessian, i.e. the direct 9x9 projection.
  Matrix9d direct = h;
  project_to_psd(direct);
  EXPECT_LT((projected - direct).cwiseAbs().maxCoeff(), 1e-10 * (h.cwiseAbs().maxCoeff() + 1e-300));
}

TEST(MembraneEnergy, GradientAndHessianMatchFiniteDifferences)
{
  MembraneCase c;
  c.corners << 0.1, 1.3, 0.2, -0.2, 0.1, 1.1, 0.05, 0.3, -0.2;
  c.elastic_map << 1.1, 0.2, -0.1, 0.9;
  check_membrane(c);
}

TEST(MembraneEnergy, CompressedTriangleMatches)
{
  MembraneCase c;
  c.corners << 0.0, 0.5, 0.0, 0.0, 0.0, 0.6, 0.0, 0.01, 0.02;
  c.elastic_map = Eigen::Matrix2d::Identity();
  check_membrane(c);
}

TEST(MembraneEnergy, DegenerateCollinearTriangleMatches)
{
  // All three current corners on one line (rank-1 F): energy stays smooth.
  MembraneCase c;
  c.corners << 0.0, 1.0, 2.0, 0.0, 0.5, 1.0, 0.0, 0.25, 0.5;
  c.elastic_map << 1.0, 0.0, 0.0, 1.0;
  check_membrane(c);
}

TEST(MembraneEnergy, CollapsedToAPointMatches)
{
  MembraneCase c;
  c.corners = Eigen::Matrix3d::Constant(0.3);
  c.elastic_map << 2.0, 0.1, 0.0, 1.5;
  check_membrane(c);
}

TEST(MembraneEnergy, RestShapeHasZeroEnergyAndForce)
{
  const SheetMesh sheet = make_sheet_mesh(4.0, 4.0, 0.5);
  MaterialProfile material;
  MembraneEnergy energy(sheet, material);
  Positions3 x(sheet.rest_mm.rows(), 3);
  x.leftCols<2>() = sheet.rest_mm;
  x.col(2).setConstant(5.0);
  EXPECT_NEAR(energy.value(x), 0.0, 1e-15);
  EXPECT_LT(energy.gradient(x).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(PressureEnergy, GradientAndHessianMatchFiniteDifferences)
{
  Eigen::Matrix3d corners;
  corners << 0.1, 1.3, 0.2, -0.2, 0.1, 1.1, 0.05, 0.3, -0.2;
  const double p = 0.08;
  const auto value = [&](const Eigen::VectorXd& x) {
    Vector9d g;
    Matrix9d h;
    return pressure_triangle(corners_of(x), p, Derivatives::value, g, h);
  };
  const auto gradient = [&](const Eigen::VectorXd& x) {
    Vector9d g = Vector9d::Zero();
    Matrix9d h;
    pressure_triangle(corners_of(x), p, Derivatives::gradient, g, h);
    return Eigen::VectorXd(g);
  };
  const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(corners.data(), 9);
  Vector9d g = Vector9d::Zero();
  Matrix9d h = Matrix9d::Zero();
  pressure_triangle(corners, p, Derivatives::hessian, g, h);
  EXPECT_LT(relative_error(g, fd_gradient(value, x, 1e-6)), 1e-7);
  EXPECT_LT(relative_error(h, fd_jacobian(gradient, x, 1e-6)), 1e-7);
  EXPECT_LT((h - h.transpose()).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(PressureEnergy, InteriorForceIsEquationTen)
{
  // A bumpy sheet: at interior vertices -dE/dx equals -p sum(A n)/3 over the one-ring.
  const SheetMesh sheet = make_sheet_mesh(6.0, 6.0, 0.5);
  Positions3 x(sheet.rest_mm.rows(), 3);
  x.leftCols<2>() = sheet.rest_mm;
  for (Eigen::Index v = 0; v < x.rows(); ++v) {
    x(v, 2) = 3.0 + 0.3 * std::sin(x(v, 0)) * std::cos(0.7 * x(v, 1));
  }
  PressureEnergy energy(sheet.triangles);
  energy.set_pressure_pa(5000.0);
  const Eigen::VectorXd g = energy.gradient(x);
  Eigen::VectorXd expected = Eigen::VectorXd::Zero(g.size());
  for (Eigen::Index t = 0; t < sheet.triangles.rows(); ++t) {
    const Eigen::Vector3d a = x.row(sheet.triangles(t, 0));
    const Eigen::Vector3d b = x.row(sheet.triangles(t, 1));
    const Eigen::Vector3d c = x.row(sheet.triangles(t, 2));
    const Eigen::Vector3d area_normal = 0.5 * (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) {
      expected.segment<3>(3 * sheet.triangles(t, k)) += 5000.0e-6 * area_normal / 3.0;
    }
  }
  int interior = 0;
  for (Eigen::Index v = 0; v < x.rows(); ++v) {
    if (sheet.clamped[static_cast<std::size_t>(v)] == 0) {
      EXPECT_LT((g.segment<3>(3 * v) - expected.segment<3>(3 * v)).norm(), 1e-12);
      ++interior;
    }
  }
  EXPECT_GT(interior, 10);
}

TEST(ContactEnergy, GradientAndHessianMatchOnAPlane)
{
  testing::PlaneTarget bed(0.0);
  DistanceCache cache(bed, 3, 1);
  ContactEnergy energy(cache, 0.5, 0.5, 3);
  Eigen::VectorXd area(3);
  area << 1.0, 2.0, 0.5;
  energy.set_lumped_area(area);
  Positions3 x(3, 3);
  x << 0.1, 0.2, 0.3, 1.0, 1.0, -0.2, 2.0, 0.0, 0.9;  // inside the shell, below the bed, out of reach
  const auto value = [&](const Eigen::VectorXd& flat) {
    Positions3 p = Eigen::Map<const Positions3>(flat.data(), 3, 3);
    return energy.value(p);
  };
  const auto gradient = [&](const Eigen::VectorXd& flat) {
    Positions3 p = Eigen::Map<const Positions3>(flat.data(), 3, 3);
    return energy.gradient(p);
  };
  const Eigen::VectorXd flat = Eigen::Map<const Eigen::VectorXd>(x.data(), 9);
  const Eigen::VectorXd g = energy.gradient(x);
  const Eigen::MatrixXd h = Eigen::MatrixXd(energy.hessian(x));
  EXPECT_LT(relative_error(g, fd_gradient(value, flat, 1e-6)), 1e-7);
  EXPECT_LT(relative_error(h, fd_jacobian(gradient, flat, 1e-6)), 1e-7);
  // Eq. 8: force k_r M (h0/2 - d) n.
  EXPECT_NEAR(-g[2], 0.5 * 1.0 * (0.5 - 0.3), 1e-12);
  EXPECT_NEAR(-g[5], 0.5 * 2.0 * (0.5 + 0.2), 1e-12);
  EXPECT_EQ(g[8], 0.0);
}

TEST(ContactEnergy, GradientMatchesOnACurvedTarget)
{
  // Near a sphere the Hessian is Gauss-Newton (curvature dropped), the gradient exact.
  testing::SphereTarget ball(Eigen::Vector3d::Zero(), 5.0, false);
  DistanceCache cache(ball, 1, 1);
  ContactEnergy energy(cache, 0.5, 0.5, 1);
  Positions3 x(1, 3);
  x << 1.0, 2.0, 4.2;
  const auto value = [&](const Eigen::VectorXd& flat) {
    Positions3 p = Eigen::Map<const Positions3>(flat.data(), 1, 3);
    return energy.value(p);
  };
  const Eigen::VectorXd flat = Eigen::Map<const Eigen::VectorXd>(x.data(), 3);
  EXPECT_LT(relative_error(energy.gradient(x), fd_gradient(value, flat, 1e-6)), 1e-7);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(Eigen::MatrixXd(energy.hessian(x)));
  EXPECT_GE(eigen.eigenvalues().minCoeff(), -1e-14);
}

void check_friction(const Eigen::Vector3d& position)
{
  FrictionEnergy friction(0.8, 1e-3, 1);
  friction.set_lagged(0, 0.2, Eigen::Vector3d(0.2, -0.1, 1.0), Eigen::Vector3d(0.0, 0.0, 0.0));
  Positions3 x(1, 3);
  x.row(0) = position.transpose();
  const auto value = [&](const Eigen::VectorXd& flat) {
    Positions3 p = Eigen::Map<const Positions3>(flat.data(), 1, 3);
    return friction.value(p);
  };
  const auto gradient = [&](const Eigen::VectorXd& flat) {
    Positions3 p = Eigen::Map<const Positions3>(flat.data(), 1, 3);
    return friction.gradient(p);
  };
  const Eigen::VectorXd flat = position;
  const double h = 1e-8;
  EXPECT_LT(relative_error(friction.gradient(x), fd_gradient(value, flat, h)), 1e-5);
  const Eigen::MatrixXd hess = Eigen::MatrixXd(friction.hessian(x));
  EXPECT_LT(relative_error(hess, fd_jacobian(gradient, flat, h)), 1e-5);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(hess);
  EXPECT_GE(eigen.eigenvalues().minCoeff(), -1e-9 * hess.norm());
}

TEST(FrictionEnergy, SlidingRegimeMatchesFiniteDifferences)
{
  check_friction(Eigen::Vector3d(0.3, 0.2, 0.05));
}

TEST(FrictionEnergy, StickingRegimeMatchesFiniteDifferences)
{
  check_friction(Eigen::Vector3d(3e-4, -2e-4, 1e-4));
}

TEST(FrictionEnergy, SlidingForceIsCoulombBound)
{
  // Eq. 9 once sliding: |f_f| = mu |f_r|, opposite to the tangential motion.
  FrictionEnergy friction(0.8, 1e-3, 1);
  friction.set_lagged(0, 0.25, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero());
  Positions3 x(1, 3);
  x << 0.5, 0.0, 0.1;
  const Eigen::VectorXd g = friction.gradient(x);
  EXPECT_NEAR(g.norm(), 0.8 * 0.25, 1e-12);
  EXPECT_GT(g[0], 0.0);
  EXPECT_NEAR(g[2], 0.0, 1e-15);
}

}  // namespace
}  // namespace thermoform::sim
