// thermoform-sim calibrate and calibration-mold, as the user runs them.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/profile_loader.hpp"

#include "mesh/mold_loader.hpp"
#include "support/sim_cli.hpp"

namespace fs = std::filesystem;

namespace {

using CliRun = thermoform::sim::testing::CliRun;

CliRun run(const std::string& args)
{
  return thermoform::sim::testing::run_sim_cli(args);
}

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("tf-calib-cli-" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

// Heights of sheet points along a radius as calipers would give them (values
// from a forming of the default material; the fit only has to pick a cell).
const char* const k_measurements = R"({
  "schema": 1,
  "grid": {"pitch_mm": 6},
  "points": [
    {"grid": [0, 0], "height_mm": 30.5},
    {"grid": [1, 0], "height_mm": 30.5},
    {"grid": [2, 0], "height_mm": 26.0},
    {"grid": [3, 0], "height_mm": 14.0},
    {"grid": [0, 3], "height_mm": 14.0},
    {"grid": [4, 0], "height_mm": 4.0}
  ]})";

}  // namespace

TEST(CalibrateCli, CalibrationMoldWritesTheSec71Cone)
{
  TempDir dir;
  const CliRun r = run("calibration-mold --out " + (dir.path / "cone.stl").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto config = thermoform::sim::default_config_dir();
  const auto machine = thermoform::sim::resolve_machine("paper-former", config);
  const auto mold = thermoform::sim::load_mold(dir.path / "cone.stl", {}, machine);
  EXPECT_NEAR(mold.vertices_mm.col(2).maxCoeff(), 30.0, 1e-4);
  EXPECT_NEAR(mold.vertices_mm.col(0).maxCoeff(), 20.0, 1e-3);
  EXPECT_NEAR(mold.vertices_mm.col(2).minCoeff(), 0.0, 1e-9);
}

TEST(CalibrateCli, ShortGridWritesProfileMapAndRecordAndResumes)
{
  TempDir dir;
  const fs::path measurements = dir.path / "m.json";
  std::ofstream(measurements) << k_measurements;
  const std::string args = "calibrate " + measurements.string() + " --out " + (dir.path / "out").string() +
                           " --sigma0 150:450:3 --hardening 750:2250:3 --max-triangle-area 16";
  const CliRun first = run(args);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  EXPECT_NE(first.output.find("best sigma0 = "), std::string::npos) << first.output;

  const fs::path out = dir.path / "out";
  const auto fitted = thermoform::sim::load_material_profile(out / "pe-1mm-calibrated.json");
  nlohmann::json record = nlohmann::json::parse(std::ifstream(out / "calibration.json"));
  ASSERT_EQ(record["runs"].size(), 9U);
  EXPECT_DOUBLE_EQ(fitted.yield_stress_pa, record["best"]["sigma0_pa"].get<double>());
  EXPECT_DOUBLE_EQ(fitted.hardening_pa, record["best"]["K_pa"].get<double>());
  EXPECT_EQ(fitted.calibrated_from_measurement_hash, record["measurement_hash"].get<std::string>());
  double lowest = 1e9;
  for (const auto& run : record["runs"]) {
    if (run["ok"].get<bool>()) {
      lowest = std::min(lowest, run["rms_mm"].get<double>());
    }
  }
  EXPECT_DOUBLE_EQ(record["best"]["rms_mm"].get<double>(), lowest);
  EXPECT_TRUE(fs::exists(out / "error_map.png"));

  // Everything is in the journal: resuming redoes nothing and gives the same answer.
  const CliRun resumed = run(args + " --resume");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("resuming: 9 run(s) already done"), std::string::npos) << resumed.output;
  nlohmann::json again = nlohmann::json::parse(std::ifstream(out / "calibration.json"));
  EXPECT_EQ(again["best"]["sigma0_pa"], record["best"]["sigma0_pa"]);
  EXPECT_EQ(again["best"]["K_pa"], record["best"]["K_pa"]);
  EXPECT_EQ(again["best"]["rms_mm"], record["best"]["rms_mm"]);
}

TEST(CalibrateCli, BadInputIsOneLineAndExit2BeforeAnySimulation)
{
  TempDir dir;
  const fs::path measurements = dir.path / "m.json";
  std::ofstream(measurements) << k_measurements;
  const fs::path one_point = dir.path / "one.json";
  std::ofstream(one_point) << R"({"schema": 1, "points": [{"sheet_mm": [0, 0], "height_mm": 30}]})";
  struct Case {
    std::string args;
    std::string expect;
  };
  const Case cases[] = {
      {"calibrate " + (dir.path / "nope.json").string() + " --out " + dir.path.string(),
       "nope.json: no such file"},
      {"calibrate " + one_point.string() + " --out " + dir.path.string(), "cannot determine 2 parameters"},
      {"calibrate " + measurements.string() + " --out " + dir.path.string() + " --sigma0 400:100",
       "sigma0 range"},
      {"calibrate " + measurements.string() + " --out " + dir.path.string() + " --hardening -5:100",
       "K range"},
      {"calibrate " + measurements.string() + " --out " + dir.path.string() + " --sigma0 abc",
       "--sigma0 abc"},
  };
  for (const Case& c : cases) {
    const CliRun r = run(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir.path / "runs.jsonl"));
}
