#include "thermoform/sim/calibration.hpp"

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

namespace fs = std::filesystem;
using thermoform::sim::CalibrationGrid;
using thermoform::sim::CalibrationJournal;
using thermoform::sim::CalibrationOptions;
using thermoform::sim::InputError;
using thermoform::sim::Measurements;
using thermoform::sim::ParameterAxis;
using thermoform::sim::SimulatedPoints;

namespace {

struct TempDir {
  fs::path path;
  TempDir()
  {
    path = fs::temp_directory_path() /
           ("tf-calib-" + std::to_string(::getpid()) + "-" + std::to_string(counter()++));
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  static int& counter()
  {
    static int c = 0;
    return c;
  }
};

fs::path write_file(const fs::path& p, const std::string& text)
{
  std::ofstream(p) << text;
  return p;
}

// A smooth stand-in for the cone simulation: each point's formed position
// depends on sigma0 and K the way a stiffer sheet would move it (higher
// sigma0 or K: less draw). The real-simulation round trip is in
// calibration_slow_test.cpp.
Eigen::Vector3d stand_in_position(const Eigen::Vector2d& sheet, double sigma0, double k)
{
  const double r = sheet.norm();
  // sigma0 sets how deep the sheet draws, K how steeply it falls off: both identifiable.
  const double draw = 30.0 * std::pow(sigma0 / 300.0, -0.35);
  const double slope = 0.4 * std::pow(k / 1500.0, 0.5);
  const double z = std::max(0.0, draw - slope * r);
  const double pull = 1.0 + 0.01 * z;
  return {sheet.x() / pull, sheet.y() / pull, z};
}

Measurements synthetic_measurements(double sigma0, double k, double noise_mm, bool heights_only)
{
  Measurements m;
  m.source = "synthetic";
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, noise_mm);
  for (int a = -3; a <= 3; ++a) {
    for (int b = -3; b <= 3; ++b) {
      thermoform::sim::MeasuredPoint p;
      p.sheet_mm = {a * 8.0, b * 8.0};
      Eigen::Vector3d x = stand_in_position(p.sheet_mm, sigma0, k);
      x += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      if (heights_only) {
        p.height_mm = x.z();
      } else {
        p.formed_mm = x;
      }
      m.points.push_back(p);
    }
  }
  return m;
}

thermoform::sim::PointSimulator stand_in_simulator(const Measurements& m, std::atomic<int>* calls = nullptr)
{
  return [&m, calls](double sigma0, double k) {
    if (calls) {
      ++*calls;
    }
    SimulatedPoints out;
    out.ok = true;
    for (const auto& p : m.points) {
      out.formed_mm.push_back(stand_in_position(p.sheet_mm, sigma0, k));
    }
    return out;
  };
}

}  // namespace

TEST(ParameterAxis, LinearAndLogSpacingHitBothEnds)
{
  ParameterAxis lin{"sigma0", 100, 500, 5, false};
  const auto v = lin.values();
  ASSERT_EQ(v.size(), 5U);
  EXPECT_DOUBLE_EQ(v[0], 100);
  EXPECT_DOUBLE_EQ(v[1], 200);
  EXPECT_DOUBLE_EQ(v[4], 500);
  ParameterAxis log{"K", 100, 10000, 3, true};
  const auto w = log.values();
  EXPECT_NEAR(w[1], 1000, 1e-9);
  EXPECT_NEAR(w[2], 10000, 1e-9);
}

TEST(ParameterAxis, EmptyOrNegativeRangesAreNamedErrors)
{
  EXPECT_THROW((ParameterAxis{"sigma0", 500, 100, 5, false}.validate()), InputError);
  EXPECT_THROW((ParameterAxis{"sigma0", -1, 100, 5, false}.validate()), InputError);
  EXPECT_THROW((ParameterAxis{"K", 100, 100, 5, false}.validate()), InputError);
  EXPECT_THROW((ParameterAxis{"K", 100, 200, 0, false}.validate()), InputError);
  try {
    ParameterAxis{"K", 0, 200, 3, true}.validate();
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("K range"), std::string::npos) << e.what();
  }
}

TEST(Measurements, LoadsGridIndicesMillimetresAndHeights)
{
  TempDir dir;
  const fs::path f = write_file(dir.path / "m.json", R"({
    "schema": 1,
    "grid": {"pitch_mm": 5, "origin_mm": [1, 2]},
    "points": [
      {"grid": [2, -1], "height_mm": 12.5},
      {"sheet_mm": [3.5, 4.5], "formed_mm": [3, 4, 20]}
    ]})");
  const Measurements m = thermoform::sim::load_measurements(f, 55, 55);
  ASSERT_EQ(m.points.size(), 2U);
  EXPECT_DOUBLE_EQ(m.points[0].sheet_mm.x(), 11.0);
  EXPECT_DOUBLE_EQ(m.points[0].sheet_mm.y(), -3.0);
  EXPECT_DOUBLE_EQ(*m.points[0].height_mm, 12.5);
  EXPECT_FALSE(m.points[0].formed_mm);
  EXPECT_DOUBLE_EQ(m.points[1].formed_mm->z(), 20.0);
  EXPECT_EQ(m.content_hash.size(), 16U);
}

TEST(Measurements, BadFilesGiveOneLineNamingTheField)
{
  TempDir dir;
  struct Case {
    const char* json;
    const char* expect;
  };
  const Case cases[] = {
      {R"({"schema": 1, "points": [{"sheet_mm": [80, 0], "height_mm": 1}]})", "points[0]: sheet position"},
      {R"({"schema": 1, "points": [{"sheet_mm": [0, 0]}]})", "points[0]: give exactly one of formed_mm"},
      {R"({"schema": 1, "points": [{"grid": [0, 0], "height_mm": 1}]})", "grid.pitch_mm"},
      {R"({"schema": 1, "points": [], "colour": 1})", "colour: unknown key"},
      {R"({"schema": 2, "points": []})", "schema: expected 1"},
      {R"({"schema": 1, "points": [{"sheet_mm": [0, "a"], "height_mm": 1}]})",
       "sheet_mm[1]: expected a number"},
      {R"({"schema": 1, "points": [{"sheet_mm": [0, 0], "height_mm": -2}]})", "cannot be negative"},
      {R"({"schema": 1, "points": [)", "not valid JSON"},
  };
  for (const Case& c : cases) {
    const fs::path f = write_file(dir.path / "bad.json", c.json);
    try {
      (void)thermoform::sim::load_measurements(f, 55, 55);
      ADD_FAILURE() << "accepted: " << c.json;
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(c.expect), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
      EXPECT_EQ(what.rfind(f.string(), 0), 0U) << what;
    }
  }
  EXPECT_THROW((void)thermoform::sim::load_measurements(dir.path / "missing.json", 55, 55), InputError);
}

TEST(Calibration, TooFewPointsFailBeforeAnySimulationRuns)
{
  Measurements m = synthetic_measurements(300, 1500, 0.0, false);
  m.points.resize(1);
  std::atomic<int> calls{0};
  EXPECT_THROW((void)thermoform::sim::run_calibration(CalibrationGrid{}, m, stand_in_simulator(m, &calls), {},
                                                      nullptr),
               InputError);
  CalibrationGrid bad;
  bad.hardening.min = -5;
  Measurements ok = synthetic_measurements(300, 1500, 0.0, false);
  EXPECT_THROW((void)thermoform::sim::run_calibration(bad, ok, stand_in_simulator(ok, &calls), {}, nullptr),
               InputError);
  EXPECT_EQ(calls.load(), 0);
}

TEST(Calibration, FitsTheStandInBackWithinOneCellWithNoise)
{
  for (bool heights_only : {false, true}) {
    const Measurements m = synthetic_measurements(300, 1500, 0.1, heights_only);
    CalibrationGrid grid;
    grid.sigma0 = {"sigma0", 100, 500, 9, false};
    grid.hardening = {"K", 500, 2500, 9, false};
    CalibrationOptions options;
    options.threads = 2;
    const auto result = thermoform::sim::run_calibration(grid, m, stand_in_simulator(m), options, nullptr);
    ASSERT_TRUE(result.best);
    EXPECT_EQ(result.runs.size(), 81U);
    EXPECT_LE(std::abs(result.best->sigma0_pa - 300), 50.0 + 1e-9) << "heights_only " << heights_only;
    EXPECT_LE(std::abs(result.best->hardening_pa - 1500), 250.0 + 1e-9) << "heights_only " << heights_only;
    EXPECT_FALSE(result.neighbours.empty());
    for (const auto& n : result.neighbours) {
      EXPECT_GE(n.rms_mm, result.best->rms_mm);
    }
    EXPECT_NE(thermoform::sim::calibration_summary_line(result).find("best sigma0"), std::string::npos);
    EXPECT_TRUE(result.determined) << "contrast " << result.minimum_contrast;
    EXPECT_GE(result.minimum_contrast, thermoform::sim::kDeterminedContrast);
    EXPECT_GT(result.grid_spread, 2.0);
    EXPECT_EQ(thermoform::sim::calibration_summary_line(result).find("NOT DETERMINED"), std::string::npos);
  }
}

// A forming that depends only on K / sigma0 (as a rate-independent plastic
// sheet does when stresses scale together): the error valley runs along the
// diagonal, no cell is better than its neighbours, and the fit says so.
TEST(Calibration, AValleyInsteadOfAMinimumIsReportedAsNotDetermined)
{
  Measurements m = synthetic_measurements(300, 1500, 0.1, false);
  const thermoform::sim::PointSimulator ratio_only = [&m](double sigma0, double k) {
    SimulatedPoints out;
    out.ok = true;
    for (const auto& p : m.points) {
      out.formed_mm.push_back(stand_in_position(p.sheet_mm, 300.0, 1500.0 * (k / sigma0) / 5.0));
    }
    return out;
  };
  CalibrationGrid grid;
  grid.sigma0 = {"sigma0", 100, 800, 9, true};
  grid.hardening = {"K", 500, 4000, 9, true};  // same log steps: the valley follows the grid diagonal
  CalibrationOptions options;
  options.threads = 2;
  const auto result = thermoform::sim::run_calibration(grid, m, ratio_only, options, nullptr);
  ASSERT_TRUE(result.best);
  EXPECT_FALSE(result.determined) << "contrast " << result.minimum_contrast;
  EXPECT_LT(result.minimum_contrast, thermoform::sim::kDeterminedContrast);
  EXPECT_NEAR(result.best->hardening_pa / result.best->sigma0_pa, 5.0, 0.5);
  EXPECT_NE(thermoform::sim::calibration_summary_line(result).find("NOT DETERMINED"), std::string::npos);
}

TEST(Calibration, RefinementSearchesAroundTheBestCell)
{
  const Measurements m = synthetic_measurements(320, 1400, 0.0, false);
  CalibrationGrid grid;
  grid.sigma0 = {"sigma0", 100, 500, 5, false};
  grid.hardening = {"K", 500, 2500, 5, false};
  CalibrationOptions options;
  options.refine = true;
  options.refine_count = 9;  // refined steps: 25 Pa in sigma0, 125 Pa in K
  const auto result = thermoform::sim::run_calibration(grid, m, stand_in_simulator(m), options, nullptr);
  ASSERT_TRUE(result.refined_grid);
  EXPECT_EQ(result.runs.size(), 25U + 81U);
  EXPECT_DOUBLE_EQ(result.refined_grid->sigma0.min, 200);
  EXPECT_DOUBLE_EQ(result.refined_grid->sigma0.max, 400);
  ASSERT_TRUE(result.best);
  EXPECT_EQ(result.best->round, 1);
  EXPECT_LE(std::abs(result.best->sigma0_pa - 320), 25.0);
  EXPECT_LE(std::abs(result.best->hardening_pa - 1400), 125.0);
}

TEST(Calibration, ResumeAfterInterruptionGivesTheSameResult)
{
  const Measurements m = synthetic_measurements(300, 1500, 0.1, false);
  CalibrationGrid grid;
  grid.sigma0 = {"sigma0", 100, 500, 6, true};
  grid.hardening = {"K", 500, 2500, 6, false};

  const auto uninterrupted = thermoform::sim::run_calibration(grid, m, stand_in_simulator(m), {}, nullptr);

  TempDir dir;
  const fs::path journal_path = dir.path / "runs.jsonl";
  std::atomic<bool> cancel{false};
  std::atomic<int> first_calls{0};
  {
    CalibrationJournal journal(journal_path, "key-1", false);
    auto sim = stand_in_simulator(m, &first_calls);
    auto interrupting = [&](double s, double k) {
      if (first_calls.load() >= 13) {
        cancel = true;
      }
      return sim(s, k);
    };
    CalibrationOptions options;
    options.cancel = &cancel;
    options.threads = 2;
    const auto partial = thermoform::sim::run_calibration(grid, m, interrupting, options, &journal);
    EXPECT_TRUE(partial.cancelled);
    EXPECT_LT(partial.runs.size(), 36U);
  }
  // A crash mid-write leaves a torn last line: it must be ignored.
  std::ofstream(journal_path, std::ios::app) << R"({"round":0,"i":5,"j":)";

  std::atomic<int> second_calls{0};
  CalibrationJournal journal(journal_path, "key-1", true);
  const std::size_t recorded = journal.recorded().size();
  EXPECT_GE(recorded, 13U);
  const auto resumed =
      thermoform::sim::run_calibration(grid, m, stand_in_simulator(m, &second_calls), {}, &journal);
  EXPECT_FALSE(resumed.cancelled);
  EXPECT_EQ(static_cast<std::size_t>(second_calls.load()), 36U - recorded);
  ASSERT_EQ(resumed.runs.size(), uninterrupted.runs.size());
  for (std::size_t k = 0; k < resumed.runs.size(); ++k) {
    EXPECT_EQ(resumed.runs[k].i, uninterrupted.runs[k].i);
    EXPECT_EQ(resumed.runs[k].j, uninterrupted.runs[k].j);
    EXPECT_DOUBLE_EQ(resumed.runs[k].rms_mm, uninterrupted.runs[k].rms_mm);
  }
  ASSERT_TRUE(resumed.best);
  EXPECT_EQ(resumed.best->i, uninterrupted.best->i);
  EXPECT_EQ(resumed.best->j, uninterrupted.best->j);
}

TEST(Calibration, JournalOfOtherSettingsIsRefused)
{
  TempDir dir;
  const fs::path p = dir.path / "runs.jsonl";
  {
    CalibrationJournal journal(p, "grid-a", false);
  }
  EXPECT_THROW(CalibrationJournal(p, "grid-b", true), InputError);
  EXPECT_NO_THROW(CalibrationJournal(p, "grid-b", false));
}

TEST(Calibration, FailedRunsAreRecordedNotFatal)
{
  const Measurements m = synthetic_measurements(300, 1500, 0.0, false);
  CalibrationGrid grid;
  grid.sigma0 = {"sigma0", 100, 500, 3, false};
  grid.hardening = {"K", 500, 2500, 3, false};
  auto sim = stand_in_simulator(m);
  auto flaky = [&](double s, double k) {
    if (s < 150) {
      SimulatedPoints failed;
      failed.failure = "did not converge";
      return failed;
    }
    return sim(s, k);
  };
  const auto result = thermoform::sim::run_calibration(grid, m, flaky, {}, nullptr);
  int failed = 0;
  for (const auto& r : result.runs) {
    failed += r.ok ? 0 : 1;
  }
  EXPECT_EQ(failed, 3);
  ASSERT_TRUE(result.best);
  EXPECT_GT(result.best->sigma0_pa, 150);
}

TEST(Calibration, ErrorMapIsAPngOfTheGridSize)
{
  const Measurements m = synthetic_measurements(300, 1500, 0.0, false);
  CalibrationGrid grid;
  grid.sigma0 = {"sigma0", 100, 500, 4, false};
  grid.hardening = {"K", 500, 2500, 3, false};
  const auto result = thermoform::sim::run_calibration(grid, m, stand_in_simulator(m), {}, nullptr);
  TempDir dir;
  const fs::path png = dir.path / "error_map.png";
  thermoform::sim::write_error_map_png(result, png);
  if (const char* keep = std::getenv("THERMOFORM_KEEP_ERROR_MAP")) {
    fs::copy_file(png, keep, fs::copy_options::overwrite_existing);
  }
  std::ifstream in(png, std::ios::binary);
  unsigned char header[24] = {};
  in.read(reinterpret_cast<char*>(header), sizeof header);
  ASSERT_TRUE(in);
  EXPECT_EQ(header[1], 'P');
  EXPECT_EQ(header[2], 'N');
  const auto be32 = [&](int at) {
    return (std::uint32_t{header[at]} << 24) | (std::uint32_t{header[at + 1]} << 16) |
           (std::uint32_t{header[at + 2]} << 8) | header[at + 3];
  };
  const std::uint32_t cell = 480 / 4;
  EXPECT_EQ(be32(16), 90U + 4 * cell + 110);  // left margin + cells + colour bar
  EXPECT_EQ(be32(20), 40U + 3 * cell + 70);
  EXPECT_FALSE(fs::exists(dir.path / "error_map.png.tmp"));
}
