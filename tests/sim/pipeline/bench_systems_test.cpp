// `bench --write-systems`: the Newton systems the forming solves, written for trying other solvers.
#include <Eigen/SparseCholesky>
#include <filesystem>
#include <string>
#include <unsupported/Eigen/SparseExtra>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "thermoform/sim/bench.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "support/mold_test_meshes.hpp"
#include "support/sim_cli.hpp"

namespace thermoform::sim {
namespace {

struct System {
  Eigen::SparseMatrix<double> matrix;  // the whole symmetric matrix
  Eigen::VectorXd rhs;
};

System read_system(const std::filesystem::path& dir, const std::string& stem)
{
  System s;
  Eigen::SparseMatrix<double> lower;
  EXPECT_TRUE(Eigen::loadMarket(lower, (dir / (stem + ".mtx")).string()));
  EXPECT_TRUE(Eigen::loadMarketVector(s.rhs, (dir / (stem + "-rhs.mtx")).string()));
  // The file holds the lower triangle only, as its "symmetric" header says.
  for (int k = 0; k < lower.outerSize(); ++k) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(lower, k); it; ++it) {
      EXPECT_GE(it.row(), it.col()) << stem;
    }
  }
  s.matrix = lower.selfadjointView<Eigen::Lower>();
  return s;
}

TEST(BenchSystems, TheWrittenSystemsAreTheFormingsOwnAndPositiveDefinite)
{
  const test_meshes::TempDir dir;
  BenchOptions bench;
  bench.plan_stages = false;
  bench.write_systems = {1, 150};
  bench.systems_dir = dir.path();
  const std::vector<BenchRow> rows = run_bench({2500}, default_config_dir(), {}, {}, bench);
  ASSERT_EQ(rows.size(), 1u);
  const BenchRow& row = rows[0];
  // With the direct solve every system solved is one back-solve.
  EXPECT_EQ(row.systems_solved, row.back_solves);
  ASSERT_GT(row.loading_iterations, 1);
  ASSERT_LT(row.loading_iterations, 150) << "system 150 should be one of the vacuum's";
  ASSERT_EQ(row.systems_written.size(), 4u);
  const std::string stem = "cone-" + std::to_string(row.triangles) + "-system-";
  EXPECT_EQ(row.systems_written[0], dir.path() / (stem + "1.mtx"));
  EXPECT_EQ(row.systems_written[3], dir.path() / (stem + "150-rhs.mtx"));
  const System loading = read_system(dir.path(), stem + "1");
  const System vacuum = read_system(dir.path(), stem + "150");
  for (const System* s : {&loading, &vacuum}) {
    ASSERT_EQ(s->matrix.rows(), s->rhs.size());
    EXPECT_EQ(s->matrix.rows() % 3, 0) << "three rows per vertex";
    EXPECT_GT(s->rhs.norm(), 0.0) << "the forces that step reduces";
    // Factorised once by the forming, so positive definite; its Newton step goes downhill.
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(s->matrix);
    ASSERT_EQ(ldlt.info(), Eigen::Success);
    EXPECT_GT(ldlt.vectorD().minCoeff(), 0.0);
    const Eigen::VectorXd step = ldlt.solve(s->rhs);
    EXPECT_GT(step.dot(s->rhs), 0.0);
  }
  // The loading system has every unclamped vertex; by the vacuum's 30th system part of the sheet
  // is held on the mold and out of the system.
  EXPECT_LT(vacuum.matrix.rows(), loading.matrix.rows());
}

TEST(BenchSystems, BadSystemOptionsAreOneLineAndExit2)
{
  const test_meshes::TempDir dir;
  const std::string here = " --systems-dir " + dir.path().string();
  for (const auto& [options, named] : std::vector<std::pair<std::string, std::string>>{
           {"--write-systems 0" + here, "--write-systems"},
           {"--write-systems 1 --systems-dir " + (dir.path() / "absent").string(), "--systems-dir"},
           {"--write-systems 1", "--systems-dir"},
           {"--write-systems 1 --compare" + here, "--compare"},
           {"--write-systems 1 --factorizations-only" + here, "--factorizations-only"},
       }) {
    const testing::CliRun r = testing::run_sim_cli("bench --sizes 2500 --no-plan-stages " + options);
    EXPECT_EQ(r.exit_code, 2) << options << "\n" << r.output;
    EXPECT_NE(r.output.find(named), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("triangles"), std::string::npos) << "it ran: " << r.output;
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path())) << "nothing written";
}

}  // namespace
}  // namespace thermoform::sim
