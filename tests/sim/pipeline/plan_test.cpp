// The plan pipeline and the thermoform-sim plan CLI on a small machine.
#include "thermoform/sim/plan.hpp"

#include <fmt/format.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "mesh/mold_loader.hpp"
#include "mesh/mold_shapes.hpp"
#include "support/mold_test_meshes.hpp"
#include "support/sim_cli.hpp"
#include "support/small_machine.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

// A config dir with the small machine and the repository's materials, and a small cone as STL.
struct Fixture {
  test_meshes::TempDir dir;
  fs::path config;
  fs::path model;
  Fixture()
  {
    config = testing::write_small_machine_config(dir);
    MachineProfile machine;
    machine.working_area_x_mm = 40.0;
    machine.working_area_y_mm = 40.0;
    model = dir.path() / "cone.stl";
    write_stl(make_truncated_cone(8.0, 4.0, 7.0, 48, machine), model, false);
  }
  [[nodiscard]] PlanRequest request(const std::string& out) const
  {
    PlanRequest r;
    r.model_path = model;
    r.options.machine = "test-small";
    r.config_dir = config;
    r.options.max_triangle_area_mm2 = 4.0;
    r.out_dir = dir.path() / out;
    return r;
  }
};

using Process = testing::CliRun;

Process run_cli(const std::string& arguments)
{
  return testing::run_sim_cli(arguments + " --quiet");
}

TEST(Plan, WritesSummaryAndFormedSheet)
{
  const Fixture f;
  // A run killed while writing (kill -9 of the daemon) left its temporary directory: this run removes it.
  fs::create_directories(f.dir.path() / "out" / ".tmp-0badc0de");
  std::ofstream(f.dir.path() / "out" / ".tmp-0badc0de" / "pattern.png") << "half";
  const PlanReport report = run_plan(f.request("out"));
  ASSERT_TRUE(fs::exists(f.dir.path() / "out" / "summary.json"));
  ASSERT_TRUE(fs::exists(f.dir.path() / "out" / "sheet_formed.ply"));
  EXPECT_TRUE(fs::exists(f.dir.path() / "out" / "formability.json"));  // the checks ran first
  EXPECT_EQ(report.formability_path, f.dir.path() / "out" / "formability.json");
  for (const auto& entry : fs::directory_iterator(f.dir.path() / "out")) {
    EXPECT_NE(entry.path().filename().string().rfind(".tmp-", 0), 0u) << "left behind: " << entry.path();
  }
  std::ifstream in(f.dir.path() / "out" / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["inputs"]["machine"]["name"], "test-small");
  EXPECT_EQ(j["inputs"]["material"]["name"], "pe-1mm");
  EXPECT_EQ(j["inputs"]["material"]["hash"].get<std::string>().size(), 16u);
  EXPECT_EQ(j["inputs"]["membrane"], "relaxed");
  EXPECT_EQ(j["inputs"]["residual_stiffness"].get<double>(), kDefaultResidualStiffness);
  EXPECT_EQ(j["inputs"]["factorization"], "vertex_blocks");
  EXPECT_EQ(j["inputs"]["block_kernel"],
            base::name_of(fastest_block_kernel()));  // its round-off is the result's
  EXPECT_EQ(j["sheet"]["triangles"], report.sheet_triangles);
  EXPECT_GE(j["sheet"]["min_angle_deg"].get<double>(), 30.0);
  EXPECT_GT(j["stages"]["loading"]["steps"].get<int>(), 0);
  EXPECT_GT(j["stages"]["vacuum"]["newton_iterations"].get<int>(), 0);
  EXPECT_GT(j["stages"]["vacuum"]["factorizations"].get<int>(), 0);
  EXPECT_GT(j["stages"]["vacuum"]["factorization_gflop"].get<double>(), 0.0);
  EXPECT_TRUE(j["stages"]["vacuum"].contains("seconds"));
  EXPECT_GT(j["attached_fraction"].get<double>(), 0.9);
  EXPECT_GT(j["max_area_ratio"].get<double>(), 1.0);
  EXPECT_LT(j["min_thickness_mm"].get<double>(), 1.0);
  EXPECT_TRUE(j["converged"].is_boolean());
  EXPECT_TRUE(j["warnings"].is_array());
  // The formed result: pictures, glTF and the predicted colour error of the plan's default (compensated).
  for (const char* file : {"color_error.png", "preview.png", "formed.glb"}) {
    EXPECT_GT(fs::file_size(f.dir.path() / "out" / file), 1000u) << file;
  }
  const nlohmann::json& e = j["color_error"];
  EXPECT_EQ(e["plan"], "compensated");
  EXPECT_GT(e["model_area_mm2"].get<double>(), 100.0);
  EXPECT_GE(e["unreached_fraction"].get<double>(), 0.0);
  EXPECT_LT(e["unreached_fraction"].get<double>(), 0.5);
  EXPECT_LE(e["compensated"]["mean_de"].get<double>(), e["uncompensated"]["mean_de"].get<double>());
  EXPECT_GT(e["uncompensated"]["mean_de"].get<double>(), 0.0) << "the cone's wall is stretched";
  // The PLY header announces every per-vertex and per-face field, and the counts match.
  std::ifstream ply(f.dir.path() / "out" / "sheet_formed.ply");
  std::stringstream text;
  text << ply.rdbuf();
  const std::string s = text.str();
  for (const char* field : {"property double rest_x", "property uchar attached", "property int attach_step",
                            "property double area_ratio", "property double thickness_mm"}) {
    EXPECT_NE(s.find(field), std::string::npos) << field;
  }
  EXPECT_NE(s.find("element vertex " + std::to_string(report.sheet_vertices)), std::string::npos);
  EXPECT_NE(s.find("element face " + std::to_string(report.sheet_triangles)), std::string::npos);
}

TEST(Plan, PaperMembraneOptionReachesTheSimulationAndTheSummary)
{
  const Fixture f;
  const fs::path out = f.dir.path() / "field";
  const Process p =
      run_cli("plan " + f.model.string() + " --machine test-small --config-dir " + f.config.string() +
              " --max-triangle-area 4 --membrane paper --out " + out.string());
  ASSERT_EQ(p.exit_code, 0) << p.output;
  std::ifstream in(out / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["inputs"]["membrane"], "paper");
  EXPECT_EQ(j["inputs"]["residual_stiffness"].get<double>(), 0.0) << "Eq. 2 has nothing to keep";
  EXPECT_EQ(j["inputs"]["factorization"], "scalar");  // the paper's results, bit for bit
  // A different membrane gives a different vacuum solve than the default's.
  const PlanReport report = run_plan(f.request("relaxed"));
  EXPECT_NE(j["stages"]["vacuum"]["newton_iterations"].get<int>(), report.result.vacuum.newton_iterations);
}

TEST(Plan, StalePassTiffsOfAnEarlierRunAreRemoved)
{
  const Fixture f;
  const fs::path out = f.dir.path() / "out";
  fs::create_directories(out);
  // An earlier run with 12 passes, plus files that only look alike.
  for (int pass = 1; pass <= 12; ++pass) {
    std::ofstream(out / fmt::format("pattern_pass_{}.tiff", pass)) << "old";
  }
  const std::vector<std::string> decoys{"pattern_pass_07.tiff", "pattern_pass_x.tiff",
                                        "pattern_pass_13.tiff.bak", "my_pattern_pass_13.tiff",
                                        "pattern_pass_.tiff"};
  for (const std::string& name : decoys) {
    std::ofstream(out / name) << "keep";
  }
  const PlanReport report = run_plan(f.request("out"));
  const int passes = report.post_forming->pattern_passes;
  ASSERT_GE(passes, 1);
  ASSERT_LT(passes, 12);
  for (int pass = 1; pass <= 12; ++pass) {
    const fs::path tiff = out / fmt::format("pattern_pass_{}.tiff", pass);
    EXPECT_EQ(fs::exists(tiff), pass <= passes) << tiff;
    if (pass <= passes) {
      EXPECT_GT(fs::file_size(tiff), 100u) << tiff << " is still the old one";
    }
  }
  for (const std::string& name : decoys) {
    EXPECT_TRUE(fs::exists(out / name)) << name;
  }
}

TEST(Plan, TwoRunsGiveTheSameSummaryExceptTimings)
{
  const Fixture f;
  const PlanReport a = run_plan(f.request("a"));
  const PlanReport b = run_plan(f.request("b"));
  std::string sa = summary_json(a, false);
  std::string sb = summary_json(b, false);
  EXPECT_EQ(sa, sb);
  EXPECT_EQ(sa.find("seconds"), std::string::npos);
  EXPECT_NE(summary_json(a, true).find("seconds"), std::string::npos);
}

TEST(Plan, CliSucceedsAndFailsWithOneLineErrors)
{
  const Fixture f;
  const std::string common =
      "--machine test-small --config-dir " + f.config.string() + " --max-triangle-area 4";
  const Process ok =
      run_cli("plan " + f.model.string() + " " + common + " --out " + (f.dir.path() / "ok").string());
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_TRUE(fs::exists(f.dir.path() / "ok" / "summary.json"));

  struct Bad {
    std::string arguments;
    std::string must_name;
  };
  const fs::path missing = f.dir.path() / "missing.stl";
  const fs::path text = f.dir.path() / "notes.txt";
  std::ofstream(text) << "hello\n";
  for (const Bad& bad : {Bad{"plan " + missing.string() + " " + common, missing.string()},
                         Bad{"plan " + text.string() + " " + common, text.string()},
                         Bad{"plan " + f.model.string() + " " + common + " --material no-such", "no-such"},
                         Bad{"plan " + f.model.string() + " " + common + " --units furlong", "furlong"},
                         Bad{"plan " + f.model.string() + " --machine test-small --config-dir " +
                                 f.config.string() + " --max-triangle-area -1",
                             "--max-triangle-area"}}) {
    const fs::path out = f.dir.path() / "bad";
    const Process p = run_cli(bad.arguments + " --out " + out.string());
    EXPECT_EQ(p.exit_code, 2) << bad.arguments << "\n" << p.output;
    EXPECT_EQ(std::count(p.output.begin(), p.output.end(), '\n'), 1) << p.output;
    EXPECT_NE(p.output.find(bad.must_name), std::string::npos) << p.output;
    EXPECT_FALSE(fs::exists(out / "summary.json")) << bad.arguments;
  }
  const Process usage = run_cli("plan");
  EXPECT_EQ(usage.exit_code, 2);
}

TEST(Plan, BadInputThrowsInputErrorAndWritesNothing)
{
  const Fixture f;
  PlanRequest r = f.request("never");
  r.model_path = f.dir.path() / "absent.obj";
  EXPECT_THROW((void)run_plan(r), InputError);
  EXPECT_FALSE(fs::exists(f.dir.path() / "never"));
}

}  // namespace
}  // namespace thermoform::sim
