// BlockLdlt: the sheet's Newton systems factorised in 3 x 3 vertex blocks.
#include "solver/block_ldlt.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "mesh/sheet_mesher.hpp"
#include "solver/factorization_timing.hpp"
#include "solver/positive_ldlt.hpp"

namespace thermoform::sim {
namespace {

using Matrix = Eigen::SparseMatrix<double>;

// The sheet mesher's triangulation of (side - 1) x (side - 1) cells (side x side
// vertices) with a random positive semidefinite block per triangle and
// `diagonal` added: the pattern of the sheet's Hessian.
Matrix sheet_matrix(int side, double diagonal, unsigned seed, bool lower_only = false)
{
  const double cells = side - 1;
  const SheetMesh sheet = make_sheet_mesh(cells, cells, 0.5 * (1.0 + 1e-9));
  EXPECT_EQ(sheet.rest_mm.rows(), side * side);
  return random_sheet_system(sheet.triangles, static_cast<int>(sheet.rest_mm.rows()), diagonal, seed,
                             lower_only);
}

Eigen::VectorXd random_vector(Eigen::Index n, unsigned seed)
{
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Eigen::VectorXd v(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    v[i] = uniform(random);
  }
  return v;
}

double smallest_eigenvalue(const Matrix& a)
{
  const Eigen::MatrixXd dense = Eigen::MatrixXd(a);
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(dense, Eigen::EigenvaluesOnly).eigenvalues()[0];
}

TEST(BlockLdlt, SolvesASheetSystemAsEigensLdltDoes)
{
  const Matrix a = sheet_matrix(20, 1e-3, 7);
  const Eigen::VectorXd b = random_vector(a.rows(), 1);
  BlockLdlt blocks;
  blocks.analyze(a, 1);
  ASSERT_TRUE(blocks.factorize_positive(a));
  EXPECT_EQ(blocks.pivots_computed(), 400);
  Eigen::VectorXd x;
  blocks.solve(b, x);
  Eigen::SimplicialLDLT<Matrix> eigen(a);
  ASSERT_EQ(eigen.info(), Eigen::Success);
  const Eigen::VectorXd reference = eigen.solve(b);
  EXPECT_LT((a * x - b).norm(), 1e-10 * b.norm());
  EXPECT_LT((x - reference).norm(), 1e-8 * reference.norm());
  EXPECT_GT((x - reference).norm(), 0.0) << "bit-identical to the scalar factors: not a block algorithm";
}

TEST(BlockLdlt, HasAboutTheScalarFactorsFill)
{
  // The vertex graph's AMD order is as good as the scalar one: the factor holds
  // no more entries than the scalar LDL^T's (its 3 x 3 diagonal blocks aside).
  const Matrix a = sheet_matrix(30, 1e-3, 3);
  BlockLdlt blocks;
  blocks.analyze(a, 1);
  PositiveLdlt scalar;
  scalar.analyze(a, 1);
  ASSERT_TRUE(scalar.factorize_positive(a));
  const auto scalar_entries = static_cast<double>(scalar.matrixL().nestedExpression().nonZeros());
  const double block_entries = 9.0 * static_cast<double>(blocks.factor_blocks());
  EXPECT_LT(block_entries, 1.1 * scalar_entries);
  EXPECT_GT(block_entries, 0.5 * scalar_entries);
}

TEST(BlockLdlt, TakesNestedDissectionWhereItNeedsFewerFlops)
{
  // A small sheet keeps AMD's order (METIS would cost more than it saves); on a
  // 141 x 141 vertex sheet (the 40k cone's size) METIS's nested dissection has
  // less fill than the scalar AMD factors, and it still solves the system.
  const Matrix small = sheet_matrix(30, 1e-3, 3);
  BlockLdlt small_blocks;
  small_blocks.analyze(small, 1);
  EXPECT_EQ(small_blocks.ordering(), BlockLdlt::Ordering::minimum_degree);

  const Matrix large = sheet_matrix(141, 1e-3, 13);
  BlockLdlt blocks;
  blocks.analyze(large, 2);
  EXPECT_EQ(blocks.ordering(), BlockLdlt::Ordering::nested_dissection);
  PositiveLdlt scalar;
  scalar.analyze(large, 1);
  ASSERT_TRUE(scalar.factorize_positive(large));
  const auto scalar_entries = static_cast<double>(scalar.matrixL().nestedExpression().nonZeros());
  EXPECT_LT(9.0 * static_cast<double>(blocks.factor_blocks()), 0.95 * scalar_entries);
  ASSERT_TRUE(blocks.factorize_positive(large));
  const Eigen::VectorXd b = random_vector(large.rows(), 4);
  Eigen::VectorXd x;
  blocks.solve(b, x);
  EXPECT_LT((large * x - b).norm(), 1e-10 * b.norm());
}

TEST(BlockLdlt, ReadsOnlyTheLowerTriangle)
{
  const Matrix full = sheet_matrix(12, 1e-3, 5, false);
  const Matrix lower = sheet_matrix(12, 1e-3, 5, true);
  const Eigen::VectorXd b = random_vector(full.rows(), 2);
  Eigen::VectorXd x_full;
  Eigen::VectorXd x_lower;
  BlockLdlt blocks;
  blocks.analyze(full, 1);
  ASSERT_TRUE(blocks.factorize_positive(full));
  blocks.solve(b, x_full);
  BlockLdlt from_lower;
  from_lower.analyze(lower, 1);
  ASSERT_TRUE(from_lower.factorize_positive(lower));
  from_lower.solve(b, x_lower);
  EXPECT_EQ(x_full, x_lower);
}

TEST(BlockLdlt, RefactorisingWithNewValuesReusesTheAnalysis)
{
  const Matrix a = sheet_matrix(15, 1e-3, 11);
  Matrix scaled = a;
  scaled *= 3.0;
  const Eigen::VectorXd b = random_vector(a.rows(), 3);
  BlockLdlt blocks;
  blocks.analyze(a, 1);
  Eigen::VectorXd x;
  ASSERT_TRUE(blocks.factorize_positive(a));
  blocks.solve(b, x);
  EXPECT_LT((a * x - b).norm(), 1e-10 * b.norm());
  ASSERT_TRUE(blocks.factorize_positive(scaled));
  blocks.solve(b, x);
  EXPECT_LT((scaled * x - b).norm(), 1e-10 * b.norm());
}

TEST(BlockLdlt, AcceptsTheShiftsThatMakeTheMatrixPositiveDefinite)
{
  // A - s I is positive definite exactly for s below the smallest eigenvalue;
  // the factorisation must say so on either side of it, and a failed attempt
  // must not spoil the next one.
  const Matrix a = sheet_matrix(8, 0.0, 13);
  const double lambda = smallest_eigenvalue(a);
  ASSERT_GT(lambda, 0.0);
  Matrix identity(a.rows(), a.cols());
  identity.setIdentity();
  BlockLdlt blocks;
  blocks.analyze(a, 1);
  PositiveLdlt scalar;
  scalar.analyze(a, 1);
  const Eigen::VectorXd b = random_vector(a.rows(), 4);
  for (double factor : {1.5, 1.01, 0.99, 0.5, 2.0, 0.9}) {
    const Matrix shifted = a - factor * lambda * identity;
    const bool positive = factor < 1.0;
    EXPECT_EQ(blocks.factorize_positive(shifted), positive) << "shift " << factor << " x lambda_min";
    EXPECT_EQ(scalar.factorize_positive(shifted), positive) << "shift " << factor << " x lambda_min";
    if (positive) {
      Eigen::VectorXd x;
      blocks.solve(b, x);
      EXPECT_LT((shifted * x - b).norm(), 1e-8 * b.norm() / (1.0 - factor));
    }
  }
}

TEST(BlockLdlt, StopsAtTheFirstBlockThatIsNotPositiveDefinite)
{
  // A negative diagonal entry stays negative in the block's Schur complement
  // (the updates only subtract), so the factorisation fails at that vertex.
  Matrix a = sheet_matrix(10, 1e-3, 17);
  const int vertex = 57;
  a.coeffRef(3 * vertex + 1, 3 * vertex + 1) = -1.0;
  BlockLdlt blocks;
  blocks.analyze(a, 1);
  EXPECT_FALSE(blocks.factorize_positive(a));
  const std::vector<int>& order = blocks.elimination_order();
  const auto position = std::find(order.begin(), order.end(), vertex) - order.begin();
  EXPECT_EQ(blocks.pivots_computed(), position + 1);
}

TEST(BlockLdlt, ANanEntryFailsTheFactorisation)
{
  Matrix a = sheet_matrix(10, 1e-3, 19);
  a.coeffRef(3 * 20 + 2, 3 * 20) = std::numeric_limits<double>::quiet_NaN();
  a.coeffRef(3 * 20, 3 * 20 + 2) = std::numeric_limits<double>::quiet_NaN();
  BlockLdlt blocks;
  blocks.analyze(a, 1);
  EXPECT_FALSE(blocks.factorize_positive(a));
}

// `a` analysed and factorised for one thread (`serial`) and for two (`parallel`, split).
void factorise_on_one_and_two_threads(const Matrix& a, BlockLdlt& serial, BlockLdlt& parallel)
{
  serial.analyze(a, 1);
  parallel.analyze(a, 2);
  ASSERT_FALSE(serial.parallel());
  ASSERT_TRUE(parallel.parallel());
  ASSERT_TRUE(serial.factorize_positive(a));
  ASSERT_TRUE(parallel.factorize_positive(a));
}

TEST(BlockLdlt, TwoThreadsGiveTheSerialFactorsBitForBit)
{
  // The split into two subtree groups and the top rows above them is made for
  // one thread too (each group's share of the top rows is summed apart), so
  // the thread count changes the schedule and not the sums.
  const Matrix a = sheet_matrix(60, 1e-3, 23);
  const Eigen::VectorXd b = random_vector(a.rows(), 5);
  BlockLdlt serial;
  BlockLdlt parallel;
  ASSERT_NO_FATAL_FAILURE(factorise_on_one_and_two_threads(a, serial, parallel));
  EXPECT_EQ(parallel.pivots_computed(), 3600);
  Eigen::VectorXd x_serial;
  Eigen::VectorXd x_parallel;
  serial.solve(b, x_serial);
  parallel.solve(b, x_parallel);
  EXPECT_EQ(x_serial, x_parallel);
  EXPECT_LT((a * x_parallel - b).norm(), 1e-10 * b.norm());
  // The same system without the split (all rows one after another) solves it to round-off.
  BlockLdlt unsplit;
  unsplit.analyze(a, 1, std::numeric_limits<double>::infinity());
  ASSERT_TRUE(unsplit.factorize_positive(a));
  Eigen::VectorXd x_unsplit;
  unsplit.solve(b, x_unsplit);
  EXPECT_LT((x_unsplit - x_parallel).norm(), 1e-10 * x_unsplit.norm());
  // An indefinite matrix fails on two threads too, whether a group meets it or
  // the top rows do (the vertex eliminated last is a top row).
  Matrix indefinite = a;
  indefinite.coeffRef(0, 0) = -1.0;
  EXPECT_FALSE(parallel.factorize_positive(indefinite));
  EXPECT_LT(parallel.pivots_computed(), 3600);
  const int last = 3 * parallel.elimination_order().back();
  Matrix top_indefinite = a;
  top_indefinite.coeffRef(last, last) = -1.0;
  EXPECT_FALSE(parallel.factorize_positive(top_indefinite));
  EXPECT_EQ(parallel.pivots_computed(), 3600);
  EXPECT_FALSE(serial.factorize_positive(top_indefinite));
  // A top row in the middle fails while the other thread's row waits on it;
  // what it leaves must not change the next factorisation.
  const int middle = 3 * parallel.elimination_order()[parallel.elimination_order().size() - 12];
  Matrix middle_indefinite = a;
  middle_indefinite.coeffRef(middle, middle) = -1.0;
  EXPECT_FALSE(parallel.factorize_positive(middle_indefinite));
  EXPECT_LT(parallel.pivots_computed(), 3600);
  EXPECT_GT(parallel.pivots_computed(), 3000);  // the groups were done: it was a top row
  ASSERT_TRUE(parallel.factorize_positive(a));
  parallel.solve(b, x_parallel);
  EXPECT_EQ(x_serial, x_parallel);
}

TEST(BlockLdlt, EverySplitFactorIsSolvedByItsSplitOnBothThreads)
{
  // A small split factor (well under the 10k cone's) is solved by the split too, each group's
  // columns on the thread that factorised them: repeated two-thread solves give the one-thread
  // bits every time.
  const Matrix a = sheet_matrix(40, 1e-3, 37);
  const Eigen::VectorXd b = random_vector(a.rows(), 7);
  BlockLdlt serial;
  BlockLdlt parallel;
  ASSERT_NO_FATAL_FAILURE(factorise_on_one_and_two_threads(a, serial, parallel));
  ASSERT_LT(parallel.factor_blocks(), 20000U);
  Eigen::VectorXd x_serial;
  Eigen::VectorXd x_parallel;
  serial.solve(b, x_serial);
  for (int repeat = 0; repeat < 5; ++repeat) {
    parallel.solve(b, x_parallel);
    ASSERT_EQ(x_serial, x_parallel);
  }
  EXPECT_LT((a * x_parallel - b).norm(), 1e-10 * b.norm());
}

TEST(BlockLdlt, TheFusedKernelSolvesAsThePortableOneDoesOnEveryPartOfTheSplit)
{
  if (fastest_block_kernel() != BlockKernel::avx2_fma) {
    GTEST_SKIP() << "this processor has no AVX2 and FMA: only the portable kernel runs here";
  }
  // Split (groups, their shares of the top rows and the top rows all use the kernel, and so does
  // the split solve); each kernel on two threads gives its own one-thread bits.
  const Matrix a = sheet_matrix(60, 1e-3, 41);
  const Eigen::VectorXd b = random_vector(a.rows(), 9);
  Eigen::VectorXd x[2];
  const BlockKernel kernels[2] = {BlockKernel::portable, BlockKernel::avx2_fma};
  for (int k = 0; k < 2; ++k) {
    BlockLdlt serial;
    BlockLdlt parallel;
    serial.set_kernel(kernels[k]);
    parallel.set_kernel(kernels[k]);
    ASSERT_NO_FATAL_FAILURE(factorise_on_one_and_two_threads(a, serial, parallel));
    EXPECT_EQ(parallel.kernel(), kernels[k]);
    Eigen::VectorXd x_serial;
    serial.solve(b, x_serial);
    parallel.solve(b, x[k]);
    EXPECT_EQ(x_serial, x[k]) << base::name_of(kernels[k]);
    EXPECT_LT((a * x[k] - b).norm(), 1e-10 * b.norm()) << base::name_of(kernels[k]);
  }
  EXPECT_LT((x[1] - x[0]).norm(), 1e-12 * x[0].norm());
  EXPECT_GT((x[1] - x[0]).norm(), 0.0) << "the same bits: the fused kernel did not run";
  // Each kernel still stops at a block that is not positive definite.
  Matrix indefinite = a;
  indefinite.coeffRef(3, 3) = -1.0;
  for (const BlockKernel kernel : kernels) {
    BlockLdlt blocks;
    blocks.set_kernel(kernel);
    blocks.analyze(indefinite, 2);
    EXPECT_FALSE(blocks.factorize_positive(indefinite)) << base::name_of(kernel);
  }
}

TEST(BlockLdlt, ThePortableKernelRunsAnywhereAndIsTheOneWithoutAvx2)
{
  BlockLdlt blocks;
  EXPECT_EQ(blocks.kernel(), fastest_block_kernel());
  EXPECT_NO_THROW(blocks.set_kernel(BlockKernel::portable));
  EXPECT_EQ(blocks.kernel(), BlockKernel::portable);
  if (fastest_block_kernel() == BlockKernel::portable) {
    EXPECT_THROW(blocks.set_kernel(BlockKernel::avx2_fma), std::invalid_argument);
  } else {
    EXPECT_NO_THROW(blocks.set_kernel(BlockKernel::avx2_fma));
  }
}

// A dense matrix of 3 vertex blocks: row 1 takes L_10 and D_1's update (2 block products), row 2
// the update of y_1 by column 0, L_20 and D_2's update (3), then L_21 and D_2's update (2): 7 products
// of 27 multiply-adds. A chain of blocks eliminated from its ends has one block per column: 2 each.
// The scalar factorisation of the dense 9 x 9: its m-th entry of a column takes 2m + 3 flops.
TEST(BlockLdlt, CountsTheFlopsOfAFactorisationAsTheRowsDoThem)
{
  std::mt19937 random(41);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Eigen::MatrixXd g(9, 9);
  for (Eigen::Index k = 0; k < g.size(); ++k) {
    g.data()[k] = uniform(random);
  }
  const Eigen::MatrixXd dense = g * g.transpose() + 9.0 * Eigen::MatrixXd::Identity(9, 9);
  const Matrix a = dense.sparseView();
  BlockLdlt blocks;
  blocks.analyze(a, 1);
  ASSERT_EQ(blocks.factor_blocks(), 3U);
  EXPECT_EQ(blocks.factorization_flops(), 7 * 54.0);
  PositiveLdlt scalar;
  scalar.analyze(a, 1);
  double scalar_flops = 0.0;
  for (int c = 0; c < 9; ++c) {
    for (int m = 0; m < c; ++m) {
      scalar_flops += 2 * m + 3;
    }
  }
  EXPECT_EQ(scalar.factorization_flops(), scalar_flops);

  const int chain = 12;
  Eigen::MatrixXd banded = Eigen::MatrixXd::Zero(3 * chain, 3 * chain);
  for (int v = 0; v < chain; ++v) {
    banded.block<3, 3>(3 * v, 3 * v) = 4.0 * Eigen::Matrix3d::Identity();
    if (v + 1 < chain) {
      banded.block<3, 3>(3 * v + 3, 3 * v).setConstant(-0.1);
      banded.block<3, 3>(3 * v, 3 * v + 3).setConstant(-0.1);
    }
  }
  BlockLdlt path;
  path.analyze(banded.sparseView(), 1);
  ASSERT_EQ(path.factor_blocks(), static_cast<std::size_t>(chain - 1)) << "the order must leave no fill";
  EXPECT_EQ(path.factorization_flops(), (chain - 1) * 2 * 54.0);
  EXPECT_TRUE(path.factorize_positive(banded.sparseView()));
}

TEST(BlockLdlt, TheBenchTimesBothFactorisationsOnTheSameSystem)
{
  const FactorizationRow row = time_factorizations(sheet_matrix(20, 1e-3, 29), 2);
  EXPECT_EQ(row.dofs, 1200);
  EXPECT_GT(row.scalar_entries, 0);
  EXPECT_GT(row.block_entries, 0);
  // The same fill takes about the same flops in blocks (1-2 % fewer entries, below).
  EXPECT_GT(row.block_flops, 0.5 * row.scalar_flops);
  EXPECT_LT(row.block_flops, 1.5 * row.scalar_flops);
  for (int t = 0; t < 2; ++t) {
    EXPECT_GT(row.scalar_ms[t], 0.0);
    EXPECT_GT(row.block_ms[t], 0.0);
    EXPECT_GT(row.portable_block_ms[t], 0.0);
  }
  EXPECT_GT(row.portable_block_solve_ms, 0.0);
  EXPECT_EQ(row.block_kernel, fastest_block_kernel());
  EXPECT_GT(row.solution_difference, 0.0);
  EXPECT_LT(row.solution_difference, 1e-8);
  Matrix indefinite = sheet_matrix(6, 1e-3, 31);
  indefinite.coeffRef(0, 0) = -1.0;
  EXPECT_THROW((void)time_factorizations(indefinite, 1), std::logic_error);
}

TEST(BlockLdlt, RejectsAMatrixThatIsNotInVertexBlocks)
{
  Matrix a(7, 7);
  a.setIdentity();
  BlockLdlt blocks;
  EXPECT_THROW(blocks.analyze(a, 1), std::invalid_argument);
}

}  // namespace
}  // namespace thermoform::sim
