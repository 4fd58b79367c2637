// Hinge bending: topology, the angle and its closed-form gradient against
// finite differences, and the Gauss-Newton Hessian where it is exact (flat).
#include "energies/bending_energy.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <utility>

#include <gtest/gtest.h>

#include "mesh/sheet_mesher.hpp"

namespace thermoform::sim {
namespace {

// c, a, b, d of a hinge along the y axis folded by `fold` rad about it.
std::array<Eigen::Vector3d, 4> folded(double fold)
{
  const Eigen::Vector3d a(0, 0, 0);
  const Eigen::Vector3d b(0, 1, 0);
  const Eigen::Vector3d c(-1, 0.4, 0);
  const Eigen::Vector3d d = Eigen::AngleAxisd(fold, Eigen::Vector3d::UnitY()) * Eigen::Vector3d(1, 0.7, 0);
  return {c, a, b, d};
}

TEST(BendingEnergy, HingesAreTheInteriorEdgesOnce)
{
  const SheetMesh sheet = make_sheet_mesh(20, 20, 4.0);
  const Hinges hinges = make_hinges(sheet.triangles);
  std::set<std::pair<int, int>> edges;
  std::set<std::pair<int, int>> boundary;
  std::map<std::pair<int, int>, int> uses;
  for (Eigen::Index t = 0; t < sheet.triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int u = sheet.triangles(t, k);
      const int v = sheet.triangles(t, (k + 1) % 3);
      ++uses[{std::min(u, v), std::max(u, v)}];
    }
  }
  int interior = 0;
  for (const auto& [edge, n] : uses) {
    interior += n == 2 ? 1 : 0;
  }
  EXPECT_EQ(hinges.rows(), interior);
  for (Eigen::Index h = 0; h < hinges.rows(); ++h) {
    const auto key =
        std::make_pair(std::min(hinges(h, 1), hinges(h, 2)), std::max(hinges(h, 1), hinges(h, 2)));
    EXPECT_TRUE(edges.insert(key).second) << "edge listed twice";
    EXPECT_EQ(uses[key], 2);
    EXPECT_NE(hinges(h, 0), hinges(h, 3));
  }
  // The flat rest sheet has no angle anywhere.
  Positions3 x(sheet.rest_mm.rows(), 3);
  x.leftCols<2>() = sheet.rest_mm;
  x.col(2).setZero();
  for (Eigen::Index h = 0; h < hinges.rows(); ++h) {
    EXPECT_NEAR(hinge_angle(x.row(hinges(h, 0)), x.row(hinges(h, 1)), x.row(hinges(h, 2)),
                            x.row(hinges(h, 3)), nullptr),
                0.0, 1e-12);
  }
}

TEST(BendingEnergy, AngleIsTheFoldAndFlipsSignWithIt)
{
  for (double fold : {0.3, 1.0, 2.0}) {
    const auto p = folded(fold);
    const double up = hinge_angle(p[0], p[1], p[2], p[3], nullptr);
    const auto q = folded(-fold);
    const double down = hinge_angle(q[0], q[1], q[2], q[3], nullptr);
    EXPECT_NEAR(std::abs(up), fold, 1e-12);
    EXPECT_NEAR(up, -down, 1e-12);
  }
}

TEST(BendingEnergy, AngleGradientMatchesFiniteDifferences)
{
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  for (double fold : {0.0, 0.2, -0.8, 1.5}) {
    auto p = folded(fold);
    for (auto& v : p) {
      v += Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
    }
    Vector12d g;
    (void)hinge_angle(p[0], p[1], p[2], p[3], &g);
    for (int i = 0; i < 12; ++i) {
      auto plus = p;
      auto minus = p;
      constexpr double step = 1e-6;
      plus[static_cast<std::size_t>(i / 3)][i % 3] += step;
      minus[static_cast<std::size_t>(i / 3)][i % 3] -= step;
      const double fd = (hinge_angle(plus[0], plus[1], plus[2], plus[3], nullptr) -
                         hinge_angle(minus[0], minus[1], minus[2], minus[3], nullptr)) /
                        (2 * step);
      EXPECT_NEAR(g[i], fd, 1e-6 * (1 + std::abs(fd))) << "fold " << fold << " dof " << i;
    }
  }
}

TEST(BendingEnergy, GradientAndFlatHessianMatchFiniteDifferences)
{
  SheetMesh sheet;
  sheet.rest_mm.resize(4, 2);
  sheet.rest_mm << -1, 0.4, 0, 0, 0, 1, 1, 0.7;
  sheet.triangles.resize(2, 3);
  sheet.triangles << 0, 1, 2, 3, 2, 1;
  const Hinges hinges = make_hinges(sheet.triangles);
  ASSERT_EQ(hinges.rows(), 1);
  const BendingEnergy energy(hinges, sheet, 0.01);
  const auto total = [&](const Positions3& x, Vector12d* g, Matrix12d* h) {
    double value = 0;
    Vector12d gg = Vector12d::Zero();
    Matrix12d hh = Matrix12d::Zero();
    energy.element(0, x, h ? Derivatives::hessian : Derivatives::gradient, value, gg, hh);
    if (g) {
      // reorder from hinge order (c, a, b, d) to vertex order
      for (int k = 0; k < 4; ++k) {
        g->segment<3>(3 * hinges(0, k)) = gg.segment<3>(3 * k);
      }
    }
    if (h) {
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) {
          h->block<3, 3>(3 * hinges(0, r), 3 * hinges(0, c)) = hh.block<3, 3>(3 * r, 3 * c);
        }
      }
    }
    return value;
  };
  Positions3 flat(4, 3);
  flat.leftCols<2>() = sheet.rest_mm;
  flat.col(2).setZero();
  // Tilt it rigidly: still flat, still zero energy.
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Positions3 x = (flat * tilt.transpose()).eval();
  Vector12d g0;
  Matrix12d h0;
  EXPECT_NEAR(total(x, &g0, &h0), 0.0, 1e-20);
  EXPECT_LT(g0.norm(), 1e-12);
  // At the flat state the Gauss-Newton Hessian is the exact one.
  for (int i = 0; i < 12; ++i) {
    Positions3 plus = x;
    Positions3 minus = x;
    plus(i / 3, i % 3) += 1e-6;
    minus(i / 3, i % 3) -= 1e-6;
    Vector12d gp;
    Vector12d gm;
    (void)total(plus, &gp, nullptr);
    (void)total(minus, &gm, nullptr);
    const Vector12d column = (gp - gm) / 2e-6;
    EXPECT_LT((column - h0.col(i)).norm(), 1e-6 * (1 + h0.col(i).norm())) << "dof " << i;
  }
  // Away from flat: the gradient against the energy's finite differences.
  x(3, 2) += 0.4;
  x(0, 1) -= 0.2;
  Vector12d g;
  Matrix12d h;
  (void)total(x, &g, &h);
  for (int i = 0; i < 12; ++i) {
    Positions3 plus = x;
    Positions3 minus = x;
    plus(i / 3, i % 3) += 1e-6;
    minus(i / 3, i % 3) -= 1e-6;
    const double fd = (total(plus, nullptr, nullptr) - total(minus, nullptr, nullptr)) / 2e-6;
    EXPECT_NEAR(g[i], fd, 1e-7 * (1 + std::abs(fd))) << "dof " << i;
  }
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Matrix12d>(h).eigenvalues().minCoeff(), -1e-12);
}

}  // namespace
}  // namespace thermoform::sim
