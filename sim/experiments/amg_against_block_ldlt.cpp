// hypre's BoomerAMG as the preconditioner of CG against BlockLdlt, on Newton systems the forming
// wrote (`thermoform-sim bench --write-systems`): docs/notes/algebraic-multigrid.md.
//   amg-against-block-ldlt [--tolerance T] STEM...   (STEM.mtx and STEM-rhs.mtx)
// Built only with -DTHERMOFORM_AMG_EXPERIMENT=ON (libhypre-dev, which the project does not use).
#include <HYPRE.h>
#include <HYPRE_parcsr_ls.h>
#include <fmt/format.h>
#include <mpi.h>

#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <numeric>
#include <string>
#include <unsupported/Eigen/SparseExtra>
#include <vector>

#include "solver/block_ldlt.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using Matrix = Eigen::SparseMatrix<double>;

double ms_since(Clock::time_point start)
{
  return 1e3 * std::chrono::duration<double>(Clock::now() - start).count();
}

// BoomerAMG settings tried. All: PMIS coarsening, extended+i interpolation with at most 4 entries
// per row, one symmetric Gauss-Seidel sweep, one V-cycle per CG iteration.
struct AmgVariant {
  const char* name;
  bool nodal;               // the three rows of a vertex coarsened together (systems AMG)
  double strong_threshold;  // hypre's default for 2D is 0.25
  int aggressive_levels;    // levels of aggressive coarsening: cheaper setup, weaker cycle
};

constexpr AmgVariant kVariants[] = {
    {"scalar", false, 0.25, 0},
    {"nodal", true, 0.25, 0},
    {"nodal, threshold 0.5", true, 0.5, 0},
    {"nodal, threshold 0.5, aggressive", true, 0.5, 1},
};

struct AmgRun {
  double setup_ms = 0.0;
  double solve_ms = 0.0;
  int iterations = 0;
  Eigen::VectorXd x;
};

AmgRun run_amg(const Matrix& full, const Eigen::VectorXd& b, const AmgVariant& variant, double tolerance)
{
  const int n = static_cast<int>(full.rows());
  const Eigen::SparseMatrix<double, Eigen::RowMajor> rows = full;
  HYPRE_IJMatrix a = nullptr;
  HYPRE_IJMatrixCreate(MPI_COMM_WORLD, 0, n - 1, 0, n - 1, &a);
  HYPRE_IJMatrixSetObjectType(a, HYPRE_PARCSR);
  HYPRE_IJMatrixInitialize(a);
  for (HYPRE_BigInt r = 0; r < n; ++r) {
    const int begin = rows.outerIndexPtr()[r];
    HYPRE_Int count = rows.outerIndexPtr()[r + 1] - begin;
    const std::vector<HYPRE_BigInt> cols(rows.innerIndexPtr() + begin, rows.innerIndexPtr() + begin + count);
    HYPRE_IJMatrixSetValues(a, 1, &count, &r, cols.data(), rows.valuePtr() + begin);
  }
  HYPRE_IJMatrixAssemble(a);
  std::vector<HYPRE_BigInt> index(static_cast<std::size_t>(n));
  std::iota(index.begin(), index.end(), 0);
  const auto make_vector = [&](const double* values) {
    HYPRE_IJVector v = nullptr;
    HYPRE_IJVectorCreate(MPI_COMM_WORLD, 0, n - 1, &v);
    HYPRE_IJVectorSetObjectType(v, HYPRE_PARCSR);
    HYPRE_IJVectorInitialize(v);
    HYPRE_IJVectorSetValues(v, n, index.data(), values);
    HYPRE_IJVectorAssemble(v);
    return v;
  };
  const std::vector<double> zero(static_cast<std::size_t>(n), 0.0);
  HYPRE_IJVector rhs = make_vector(b.data());
  HYPRE_IJVector x = make_vector(zero.data());
  HYPRE_ParCSRMatrix par_a = nullptr;
  HYPRE_ParVector par_b = nullptr;
  HYPRE_ParVector par_x = nullptr;
  HYPRE_IJMatrixGetObject(a, reinterpret_cast<void**>(&par_a));
  HYPRE_IJVectorGetObject(rhs, reinterpret_cast<void**>(&par_b));
  HYPRE_IJVectorGetObject(x, reinterpret_cast<void**>(&par_x));

  HYPRE_Solver pcg = nullptr;
  HYPRE_Solver amg = nullptr;
  HYPRE_ParCSRPCGCreate(MPI_COMM_WORLD, &pcg);
  HYPRE_PCGSetMaxIter(pcg, 2000);
  HYPRE_PCGSetTol(pcg, tolerance);
  HYPRE_PCGSetTwoNorm(pcg, 1);
  HYPRE_BoomerAMGCreate(&amg);
  HYPRE_BoomerAMGSetPrintLevel(amg, 0);
  HYPRE_BoomerAMGSetCoarsenType(amg, 8);
  HYPRE_BoomerAMGSetInterpType(amg, 6);
  HYPRE_BoomerAMGSetPMaxElmts(amg, 4);
  HYPRE_BoomerAMGSetRelaxType(amg, 6);
  HYPRE_BoomerAMGSetNumSweeps(amg, 1);
  HYPRE_BoomerAMGSetTol(amg, 0.0);
  HYPRE_BoomerAMGSetMaxIter(amg, 1);
  HYPRE_BoomerAMGSetStrongThreshold(amg, variant.strong_threshold);
  HYPRE_BoomerAMGSetAggNumLevels(amg, variant.aggressive_levels);
  if (variant.nodal) {
    HYPRE_BoomerAMGSetNumFunctions(amg, 3);
    HYPRE_BoomerAMGSetNodal(amg, 4);
  }
  HYPRE_PCGSetPrecond(pcg, reinterpret_cast<HYPRE_PtrToSolverFcn>(HYPRE_BoomerAMGSolve),
                      reinterpret_cast<HYPRE_PtrToSolverFcn>(HYPRE_BoomerAMGSetup), amg);
  AmgRun run;
  auto started = Clock::now();
  HYPRE_ParCSRPCGSetup(pcg, par_a, par_b, par_x);
  run.setup_ms = ms_since(started);
  started = Clock::now();
  HYPRE_ParCSRPCGSolve(pcg, par_a, par_b, par_x);
  run.solve_ms = ms_since(started);
  HYPRE_Int iterations = 0;
  HYPRE_PCGGetNumIterations(pcg, &iterations);
  run.iterations = static_cast<int>(iterations);
  run.x.resize(n);
  HYPRE_IJVectorGetValues(x, n, index.data(), run.x.data());
  HYPRE_BoomerAMGDestroy(amg);
  HYPRE_ParCSRPCGDestroy(pcg);
  HYPRE_IJVectorDestroy(x);
  HYPRE_IJVectorDestroy(rhs);
  HYPRE_IJMatrixDestroy(a);
  return run;
}

// Best of `repetitions`, in ms.
template <class Work>
double best_ms(int repetitions, const Work& work)
{
  double best = 1e300;
  for (int r = 0; r < repetitions; ++r) {
    const auto started = Clock::now();
    work();
    best = std::min(best, ms_since(started));
  }
  return best;
}

}  // namespace

int main(int argc, char** argv)
{
  MPI_Init(&argc, &argv);
  double tolerance = 1e-8;
  std::vector<std::string> stems;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--tolerance" && i + 1 < argc) {
      tolerance = std::atof(argv[++i]);
    } else {
      stems.push_back(arg);
    }
  }
  fmt::print(
      "| system | dofs | product with A ms | factorise ms, 1 / 2 threads | back-solve ms | AMG | setup ms | "
      "CG it. | solve ms | AMG / factorisation (2 threads) "
      "|\n|---|---:|---:|---:|---:|---|---:|---:|---:|---:|\n");
  for (const std::string& stem : stems) {
    Matrix lower;
    Eigen::VectorXd b;
    if (!Eigen::loadMarket(lower, stem + ".mtx") || !Eigen::loadMarketVector(b, stem + "-rhs.mtx")) {
      fmt::print(stderr, "{0}: cannot read {0}.mtx and {0}-rhs.mtx\n", stem);
      MPI_Finalize();
      return 2;
    }
    const Matrix full = lower.selfadjointView<Eigen::Lower>();
    double factorise_ms[2] = {0.0, 0.0};
    Eigen::VectorXd direct;
    double solve_ms = 0.0;
    for (int threads = 1; threads <= 2; ++threads) {
      thermoform::sim::BlockLdlt ldlt;
      ldlt.analyze(lower, threads);
      bool positive = true;
      factorise_ms[threads - 1] = best_ms(5, [&] { positive = ldlt.factorize_positive(lower); });
      if (!positive) {
        fmt::print(stderr, "{}: not positive definite\n", stem);
        MPI_Finalize();
        return 2;
      }
      solve_ms = best_ms(5, [&] { ldlt.solve(b, direct); });
    }
    Eigen::VectorXd product(full.rows());
    const double product_ms = best_ms(20, [&] { product.noalias() = full * direct; });
    for (const AmgVariant& variant : kVariants) {
      const AmgRun run = run_amg(full, b, variant, tolerance);
      fmt::print("| {} | {} | {:.2f} | {:.1f} / {:.1f} | {:.2f} | {} | {:.1f} | {} | {:.1f} | {:.1f} |\n",
                 stem, full.rows(), product_ms, factorise_ms[0], factorise_ms[1], solve_ms, variant.name,
                 run.setup_ms, run.iterations, run.solve_ms,
                 (run.setup_ms + run.solve_ms) / (factorise_ms[1] + solve_ms));
      if ((run.x - direct).norm() > 1e3 * tolerance * direct.norm()) {
        fmt::print(stderr, "{}: {}: CG ended {:.1e} from the direct solution\n", stem, variant.name,
                   (run.x - direct).norm() / direct.norm());
      }
    }
  }
  MPI_Finalize();
  return 0;
}
