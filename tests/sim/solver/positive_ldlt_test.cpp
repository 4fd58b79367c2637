// PositiveLdlt: Eigen's LDL^T where it succeeds, an early stop where it cannot.
#include "solver/positive_ldlt.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace thermoform::sim {
namespace {

using Matrix = Eigen::SparseMatrix<double>;

// The lower triangle of a grid Laplacian with 3 dofs per node, random
// couplings and `diagonal` added: sparse like the sheet's Hessian.
Matrix grid_matrix(int side, double diagonal, unsigned seed)
{
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> coupling(-1.0, -0.1);
  const int nodes = side * side;
  std::vector<Eigen::Triplet<double>> entries;
  std::vector<double> row_sum(static_cast<std::size_t>(3 * nodes), 0.0);
  const auto couple = [&](int a, int b) {
    for (int i = 0; i < 3; ++i) {
      const double w = coupling(random);
      const int r = 3 * std::max(a, b) + i;
      const int c = 3 * std::min(a, b) + i;
      entries.emplace_back(r, c, w);
      row_sum[static_cast<std::size_t>(r)] += std::abs(w);
      row_sum[static_cast<std::size_t>(c)] += std::abs(w);
    }
  };
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x) {
      const int v = y * side + x;
      if (x + 1 < side) {
        couple(v, v + 1);
      }
      if (y + 1 < side) {
        couple(v, v + side);
      }
    }
  }
  for (int r = 0; r < 3 * nodes; ++r) {
    entries.emplace_back(r, r, row_sum[static_cast<std::size_t>(r)] + diagonal);
  }
  Matrix m(3 * nodes, 3 * nodes);
  m.setFromTriplets(entries.begin(), entries.end());
  m.makeCompressed();
  return m;
}

TEST(PositiveLdlt, EqualsEigensFactorsBitForBitOnAPositiveDefiniteMatrix)
{
  const Matrix a = grid_matrix(20, 1e-3, 7);
  Eigen::SimplicialLDLT<Matrix> eigen;
  eigen.compute(a);
  ASSERT_EQ(eigen.info(), Eigen::Success);
  PositiveLdlt ours;
  ours.analyze(a, 1);
  ASSERT_TRUE(ours.factorize_positive(a));
  EXPECT_EQ(ours.info(), Eigen::Success);
  EXPECT_EQ(ours.pivots_computed(), a.rows());
  ASSERT_EQ(ours.vectorD().size(), eigen.vectorD().size());
  for (Eigen::Index k = 0; k < a.rows(); ++k) {
    ASSERT_EQ(ours.vectorD()[k], eigen.vectorD()[k]) << "pivot " << k;
  }
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(a.rows(), -1.0, 2.0);
  const Eigen::VectorXd x_ours = ours.solve(b);
  const Eigen::VectorXd x_eigen = eigen.solve(b);
  for (Eigen::Index k = 0; k < a.rows(); ++k) {
    ASSERT_EQ(x_ours[k], x_eigen[k]) << "row " << k;
  }
  EXPECT_LT((a.selfadjointView<Eigen::Lower>() * x_ours - b).norm(), 1e-9 * b.norm());
}

TEST(PositiveLdlt, RefactorisingWithNewValuesReusesTheAnalysis)
{
  Matrix a = grid_matrix(12, 1e-2, 3);
  PositiveLdlt ours;
  ours.analyze(a, 1);
  ASSERT_TRUE(ours.factorize_positive(a));
  for (Eigen::Index k = 0; k < a.nonZeros(); ++k) {
    a.valuePtr()[k] *= 1.0 + 1e-3 * static_cast<double>(k % 7);
  }
  ASSERT_TRUE(ours.factorize_positive(a));
  Eigen::SimplicialLDLT<Matrix> eigen(a);
  const Eigen::VectorXd b = Eigen::VectorXd::Ones(a.rows());
  EXPECT_EQ(ours.solve(b), eigen.solve(b));
}

TEST(PositiveLdlt, StopsAtTheFirstPivotThatIsNotPositive)
{
  // Negative definite: the very first pivot fails, whatever the ordering.
  Matrix a = grid_matrix(10, 1.0, 5);
  a *= -1.0;
  PositiveLdlt ours;
  ours.analyze(a, 1);
  EXPECT_FALSE(ours.factorize_positive(a));
  EXPECT_EQ(ours.info(), Eigen::NumericalIssue);
  EXPECT_EQ(ours.pivots_computed(), 1);
}

TEST(PositiveLdlt, RejectsAnIndefiniteMatrixThatEigensLdltFactorises)
{
  // Shifted down by more than the smallest eigenvalue: Eigen's LDL^T succeeds
  // (no zero pivot) with some negative pivots; ours reports it as failed.
  Matrix a = grid_matrix(10, 0.0, 11);
  for (Eigen::Index k = 0; k < a.rows(); ++k) {
    a.coeffRef(k, k) -= 0.5;
  }
  Eigen::SimplicialLDLT<Matrix> eigen(a);
  ASSERT_EQ(eigen.info(), Eigen::Success);
  ASSERT_LT(eigen.vectorD().minCoeff(), 0.0);
  PositiveLdlt ours;
  ours.analyze(a, 1);
  EXPECT_FALSE(ours.factorize_positive(a));
  EXPECT_LE(ours.pivots_computed(), a.rows());
}

TEST(PositiveLdlt, ANanEntryFailsTheFactorisation)
{
  Matrix a = grid_matrix(6, 1.0, 2);
  a.coeffRef(0, 0) = std::numeric_limits<double>::quiet_NaN();
  PositiveLdlt ours;
  ours.analyze(a, 1);
  EXPECT_FALSE(ours.factorize_positive(a));
}

TEST(PositiveLdlt, TwoThreadsGiveTheSerialFactorsBitForBit)
{
  // 50 x 50 nodes, 7500 dofs: enough work for the elimination tree split.
  const Matrix a = grid_matrix(50, 1e-3, 13);
  PositiveLdlt serial;
  serial.analyze(a, 1);
  ASSERT_TRUE(serial.factorize_positive(a));
  PositiveLdlt two;
  two.analyze(a, 2);
  ASSERT_TRUE(two.parallel()) << "the split must engage on this matrix";
  for (int repeat = 0; repeat < 3; ++repeat) {
    ASSERT_TRUE(two.factorize_positive(a));
    ASSERT_EQ(two.pivots_computed(), a.rows());
    for (Eigen::Index k = 0; k < a.rows(); ++k) {
      ASSERT_EQ(two.vectorD()[k], serial.vectorD()[k]) << "pivot " << k;
    }
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(a.rows(), 1.0, -3.0);
    ASSERT_EQ(two.solve(b), serial.solve(b));
  }
  Eigen::SimplicialLDLT<Matrix> eigen(a);
  EXPECT_EQ(two.solve(Eigen::VectorXd::Ones(a.rows())), eigen.solve(Eigen::VectorXd::Ones(a.rows())));
}

TEST(PositiveLdlt, TwoThreadsStopOnANegativePivotAndRecover)
{
  Matrix a = grid_matrix(50, 1e-3, 17);
  PositiveLdlt two;
  two.analyze(a, 2);
  ASSERT_TRUE(two.parallel());
  Matrix indefinite = a;
  for (Eigen::Index k = 0; k < a.rows(); ++k) {
    indefinite.coeffRef(k, k) -= 0.5;
  }
  EXPECT_FALSE(two.factorize_positive(indefinite));
  EXPECT_LT(two.pivots_computed(), a.rows());
  // The next factorisation of the same pattern is unaffected by the stop.
  ASSERT_TRUE(two.factorize_positive(a));
  Eigen::SimplicialLDLT<Matrix> eigen(a);
  EXPECT_EQ(two.solve(Eigen::VectorXd::Ones(a.rows())), eigen.solve(Eigen::VectorXd::Ones(a.rows())));
}

}  // namespace
}  // namespace thermoform::sim
