#include "solver/factorization_timing.hpp"

#include <chrono>
#include <random>
#include <stdexcept>
#include <vector>

#include "solver/block_ldlt.hpp"
#include "solver/positive_ldlt.hpp"

namespace thermoform::sim {

Eigen::SparseMatrix<double> random_sheet_system(const Triangles& triangles, int vertex_count, double diagonal,
                                                unsigned seed, bool lower_only)
{
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(static_cast<std::size_t>(triangles.rows()) * 81 +
                  3 * static_cast<std::size_t>(vertex_count));
  for (Eigen::Index t = 0; t < triangles.rows(); ++t) {
    Eigen::Matrix<double, 9, 6> g;
    for (Eigen::Index k = 0; k < g.size(); ++k) {
      g.data()[k] = uniform(random);
    }
    const Eigen::Matrix<double, 9, 9> h = g * g.transpose();
    for (int r = 0; r < 9; ++r) {
      for (int c = 0; c < 9; ++c) {
        const int row = 3 * triangles(t, r / 3) + r % 3;
        const int col = 3 * triangles(t, c / 3) + c % 3;
        if (!lower_only || row >= col) {
          entries.emplace_back(row, col, h(r, c));
        }
      }
    }
  }
  for (int dof = 0; dof < 3 * vertex_count; ++dof) {
    entries.emplace_back(dof, dof, diagonal);
  }
  Eigen::SparseMatrix<double> a(3 * vertex_count, 3 * vertex_count);
  a.setFromTriplets(entries.begin(), entries.end());
  a.makeCompressed();
  return a;
}

FactorizationRow time_factorizations(const Eigen::SparseMatrix<double>& a, int repetitions)
{
  using Clock = std::chrono::steady_clock;
  const auto ms_each = [repetitions](Clock::time_point from, Clock::time_point to) {
    return std::chrono::duration<double, std::milli>(to - from).count() / repetitions;
  };
  FactorizationRow row;
  row.dofs = static_cast<int>(a.rows());
  const Eigen::VectorXd b = Eigen::VectorXd::Ones(a.rows());
  for (int threads = 1; threads <= 2; ++threads) {
    PositiveLdlt scalar;
    scalar.analyze(a, threads);
    BlockLdlt blocks;
    blocks.analyze(a, threads);
    BlockLdlt portable;
    portable.set_kernel(BlockKernel::portable);
    portable.analyze(a, threads);
    bool positive = true;
    // Alternately, so that a change of the machine's load hits all alike.
    double scalar_ms = 0.0;
    double block_ms = 0.0;
    double portable_ms = 0.0;
    for (int r = 0; r < repetitions; ++r) {
      const auto t0 = Clock::now();
      positive = scalar.factorize_positive(a) && positive;
      const auto t1 = Clock::now();
      positive = blocks.factorize_positive(a) && positive;
      const auto t2 = Clock::now();
      positive = portable.factorize_positive(a) && positive;
      const auto t3 = Clock::now();
      scalar_ms += ms_each(t0, t1);
      block_ms += ms_each(t1, t2);
      portable_ms += ms_each(t2, t3);
    }
    if (!positive) {
      throw std::logic_error("time_factorizations: the system is not positive definite");
    }
    row.scalar_ms[threads - 1] = scalar_ms;
    row.block_ms[threads - 1] = block_ms;
    row.portable_block_ms[threads - 1] = portable_ms;
    row.block_kernel = blocks.kernel();
    row.scalar_entries = static_cast<long long>(scalar.matrixL().nestedExpression().nonZeros());
    row.block_entries = 9 * static_cast<long long>(blocks.factor_blocks());
    row.scalar_flops = scalar.factorization_flops();
    row.block_flops = blocks.factorization_flops();
    Eigen::VectorXd x_scalar;
    Eigen::VectorXd x_blocks;
    const auto t0 = Clock::now();
    for (int r = 0; r < repetitions; ++r) {
      x_scalar = scalar.solve(b);
    }
    const auto t1 = Clock::now();
    for (int r = 0; r < repetitions; ++r) {
      blocks.solve(b, x_blocks);
    }
    const auto t2 = Clock::now();
    Eigen::VectorXd x_portable;
    for (int r = 0; r < repetitions; ++r) {
      portable.solve(b, x_portable);
    }
    const auto t3 = Clock::now();
    row.scalar_solve_ms = ms_each(t0, t1);
    row.block_solve_ms = ms_each(t1, t2);
    row.portable_block_solve_ms = ms_each(t2, t3);
    row.solution_difference = (x_scalar - x_blocks).norm() / x_scalar.norm();
  }
  return row;
}

}  // namespace thermoform::sim
