// The bench table: the plan-stage columns follow the simulation's, one cell per header column.
#include "thermoform/sim/bench.hpp"

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "support/sim_cli.hpp"

namespace thermoform::sim {
namespace {

int cells(const std::string& line)
{
  return static_cast<int>(std::count(line.begin(), line.end(), '|')) - 1;
}

std::string line(const std::string& text, int index)
{
  std::size_t begin = 0;
  for (int i = 0; i < index; ++i) {
    begin = text.find('\n', begin) + 1;
  }
  return text.substr(begin, text.find('\n', begin) - begin);
}

BenchRow sample_row()
{
  BenchRow r;
  r.triangles = 2450;
  r.post_forming.pockets_seconds = 0.006;
  r.pockets_share = 0.0037;
  r.post_forming.pockets_raw = 33;
  r.post_forming.pockets_kept = 21;
  r.max_area_ratio = 1.86;
  r.post_forming.preview_seconds = 0.412;
  r.pattern_dpi = {300, 600};
  r.pattern_seconds = {0.166, 0.681};
  r.pattern_width_px = {1299, 2598};
  r.pattern_passes = {2, 2};
  return r;
}

TEST(BenchTable, PlanStageColumnsMatchTheirCells)
{
  const BenchOptions bench;
  const std::string header = bench_table_header(bench);
  const std::string row = bench_table_row(sample_row(), bench);
  EXPECT_EQ(cells(line(header, 0)), 28);
  EXPECT_EQ(cells(line(header, 1)), 28);
  EXPECT_EQ(cells(row), 28);
  EXPECT_NE(header.find("preview render s"), std::string::npos);
  EXPECT_NE(row.find("| 0.412 |"), std::string::npos) << "the preview's rendering time: " << row;
  EXPECT_NE(header.find("pattern 600 dpi s (px, passes)"), std::string::npos);
  EXPECT_NE(row.find("0.006 (0.37 %)"), std::string::npos) << row;
  EXPECT_NE(row.find("0.681 (2598, 2)"), std::string::npos) << row;
}

TEST(BenchTable, WithoutPlanStagesOnlyTheSimulationColumns)
{
  BenchOptions bench;
  bench.plan_stages = false;
  const std::string header = bench_table_header(bench);
  EXPECT_EQ(cells(line(header, 0)), 16);
  EXPECT_EQ(cells(line(header, 1)), 16);
  EXPECT_EQ(cells(bench_table_row(sample_row(), bench)), 16);
  EXPECT_EQ(header.find("pattern"), std::string::npos);
  // The machine-independent work beside the times: the plastic updates' stress evaluations too.
  BenchRow r = sample_row();
  r.plastic_stress_evaluations = 123457;
  EXPECT_NE(header.find("| plastic stress evaluations |"), std::string::npos);
  EXPECT_NE(bench_table_row(r, bench).find("| 123457 |"), std::string::npos);
  // The assemblies, and beside them the line search's energy-only evaluations.
  r.assemblies = 280;
  r.energy_evaluations = 252;
  EXPECT_NE(header.find("| assemblies (+ energy only) |"), std::string::npos);
  EXPECT_NE(bench_table_row(r, bench).find("| 280 (+252) |"), std::string::npos);
  // The time spent factorising and what one factorisation cost on average.
  r.factorizations = 376;
  r.factorization_seconds = 1.504;
  EXPECT_NE(header.find("| factorising s (ms each) |"), std::string::npos);
  EXPECT_NE(bench_table_row(r, bench).find("| 376 | 1.50 (4.0) |"), std::string::npos)
      << bench_table_row(r, bench);
  // Their flops beside them, and the rate: the work a reader can compare across machines.
  r.factorization_flops = 21.06e9;
  EXPECT_NE(header.find("| factorised Gflop (Gflop/s) |"), std::string::npos);
  EXPECT_NE(bench_table_row(r, bench).find("| 1.50 (4.0) | 21.1 (14.0) |"), std::string::npos)
      << bench_table_row(r, bench);
}

// The growth goal's slopes after the table: over the requested sizes, one line per pair of sizes.
TEST(BenchTable, PrintsTheGrowthBetweenSuccessiveSizes)
{
  std::vector<BenchRow> rows(3);
  rows[0].total_seconds = 1.0;
  rows[0].factorization_seconds = 0.5;
  rows[0].factorization_flops = 1e9;
  rows[0].assemblies = 100;
  rows[1].total_seconds = 8.0;  // 4x the size: slope 1.5
  rows[1].factorization_seconds = 4.0;
  rows[1].factorization_flops = 16e9;  // slope 2
  rows[1].assemblies = 200;            // slope 0.5
  rows[2] = rows[1];
  rows[2].total_seconds = 0.0;  // not measured: no slope
  const std::string lines = bench_growth_lines({10000, 40000, 80000}, rows);
  EXPECT_NE(lines.find("growth from 10000 to 40000 (log-log slope): total time 1.50, factorising time 1.50, "
                       "factorised flops 2.00, assemblies 0.50\n"),
            std::string::npos)
      << lines;
  EXPECT_NE(lines.find("growth from 40000 to 80000 (log-log slope): total time -, factorising time 0.00"),
            std::string::npos)
      << lines;
  EXPECT_EQ(bench_growth_lines({10000}, {rows[0]}), "");
}

// The line before the table that tells how far apart the two threads' cores are: none for one thread.
TEST(BenchTable, TheRoundTripLineIsPrintedForTwoThreadsOnly)
{
  EXPECT_EQ(core_round_trip_line(1), "");
  const std::string line = core_round_trip_line(2);
  EXPECT_EQ(line.rfind("a cache line from this thread to the helper's core and back: ", 0), 0U) << line;
  EXPECT_NE(line.find(" ns ("), std::string::npos) << line;
  EXPECT_NE(line.find(" round trips)\n\n"), std::string::npos) << line;
}

// The model's numbers: a value outside the range, or not a finite number (CLI11's own range checks let
// nan through), is one line naming the option, before anything runs.
TEST(BenchCli, ModelNumbersOutsideTheirRangeOrNotFiniteAreOneLineAndExit2)
{
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases{
      {"--bending-stiffness", {"-1", "nan", "inf", "abc"}},
      {"--residual-stiffness", {"-0.1", "1.5", "nan", "inf"}},
  };
  for (const auto& [option, values] : cases) {
    for (const std::string& value : values) {
      const testing::CliRun r = testing::run_sim_cli("bench --sizes 2500 " + option + " " + value);
      EXPECT_EQ(r.exit_code, 2) << option << " " << value << "\n" << r.output;
      EXPECT_NE(r.output.find(option), std::string::npos) << r.output;
      EXPECT_EQ(r.output.find("triangles"), std::string::npos) << "it ran: " << r.output;
    }
  }
}

// The named choices take exactly their enum's names (one table, base::enum_names): a name that is not
// one is one line naming the option and the names it takes, before anything runs.
TEST(BenchCli, NamedChoicesTakeTheirEnumsNamesAndRejectOthersInOneLine)
{
  const std::vector<std::pair<std::string, std::string>> cases{
      {"--membrane", "{relaxed,paper}"},
      {"--linear-solve", "{direct,lagged_pcg}"},
      {"--factorization", "{vertex_blocks,scalar}"},
      {"--block-kernel", "{portable,avx2_fma}"},
  };
  for (const auto& [option, names] : cases) {
    const testing::CliRun r = testing::run_sim_cli("bench --sizes 2500 " + option + " Scalar");
    EXPECT_EQ(r.exit_code, 2) << option << "\n" << r.output;
    EXPECT_NE(r.output.find(option + ": Scalar not in " + names), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("triangles"), std::string::npos) << "it ran: " << r.output;
  }
  // A name it takes runs (the portable kernel runs on any processor).
  const testing::CliRun r = testing::run_sim_cli(
      "bench --sizes 200 --no-plan-stages --factorization vertex_blocks --block-kernel portable");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("| triangles |"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace thermoform::sim
