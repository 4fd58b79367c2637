// The geometric formability checks on generated molds: what passes, what is flagged and where.
#include "thermoform/sim/formability.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "thermoform/sim/plan.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "mesh/mold_loader.hpp"
#include "mesh/mold_shapes.hpp"
#include "support/formability_molds.hpp"
#include "support/mold_test_meshes.hpp"
#include "support/sim_cli.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;
using testing::lathe;
using testing::two_posts;

MachineProfile big_machine()
{
  MachineProfile m;
  m.name = "big";
  m.working_area_x_mm = 400.0;
  m.working_area_y_mm = 400.0;
  m.max_draw_depth_mm = 200.0;
  return m;
}

MachineProfile paper_machine()
{
  MachineProfile m;
  m.name = "paper-former";
  return m;
}

std::vector<const FormabilityFinding*> of_kind(const std::vector<FormabilityFinding>& findings,
                                               const std::string& kind)
{
  std::vector<const FormabilityFinding*> out;
  for (const FormabilityFinding& f : findings) {
    if (f.kind == kind) {
      out.push_back(&f);
    }
  }
  return out;
}
// The pointers point into `findings`: a temporary would leave them dangling.
std::vector<const FormabilityFinding*> of_kind(std::vector<FormabilityFinding>&&,
                                               const std::string&) = delete;

/// How many findings of `kind` there are (for a temporary list of findings).
std::size_t count_of_kind(const std::vector<FormabilityFinding>& findings, const std::string& kind)
{
  return of_kind(findings, kind).size();
}

TEST(Formability, PaperConePassesWithoutFindings)
{
  const std::vector<FormabilityFinding> findings = check_formability(make_truncated_cone(), paper_machine());
  for (const FormabilityFinding& f : findings) {
    ADD_FAILURE() << f.kind << ": " << f.message;
  }
  EXPECT_EQ(first_error(findings), nullptr);
}

TEST(Formability, InvertedConeIsAnUndercut)
{
  // Top radius 15 over a bottom radius 8: the whole wall faces down.
  const std::vector<FormabilityFinding> findings =
      check_formability(make_truncated_cone(20.0, 15.0, 8.0, 64), paper_machine());
  const auto undercuts = of_kind(findings, "undercut");
  ASSERT_EQ(undercuts.size(), 1u);
  EXPECT_EQ(undercuts[0]->severity, FindingSeverity::warning);
  EXPECT_NEAR(undercuts[0]->measured, -std::atan(7.0 / 20.0) * 180.0 / std::numbers::pi, 0.5);
  EXPECT_EQ(undercuts[0]->faces, 128);  // the wall's 64 quads
  EXPECT_EQ(undercuts[0]->unit, "deg");
  EXPECT_EQ(first_error(findings), nullptr);  // an undercut warns, it does not stop the plan
}

TEST(Formability, MushroomCapUndersideIsAnUndercutAndTheStemIsShadowed)
{
  // Stem radius 5, 10 mm tall; cap radius 15 from z = 10 to 15.
  const Mold mold = lathe({{5.0, 0.0}, {5.0, 10.0}, {15.0, 10.0}, {15.0, 15.0}}, 48);
  const std::vector<FormabilityFinding> findings = check_formability(mold, paper_machine());
  const auto undercuts = of_kind(findings, "undercut");
  ASSERT_EQ(undercuts.size(), 1u);
  const FormabilityFinding& rim = *undercuts[0];
  EXPECT_NEAR(rim.position_mm.z(), 10.0, 1e-6);  // on the cap's underside
  const double radius = std::hypot(rim.position_mm.x(), rim.position_mm.y());
  EXPECT_GT(radius, 5.0);
  EXPECT_LT(radius, 15.0);
  EXPECT_NEAR(rim.measured, -90.0, 1e-6);
  EXPECT_NEAR(rim.area_mm2, std::numbers::pi * (15.0 * 15.0 - 5.0 * 5.0), 0.02 * 628.0);
  // The stem under the cap cannot be reached from above: 10 mm or less under the cap at z = 10.
  const auto shadowed = of_kind(findings, "shadowed");
  ASSERT_EQ(shadowed.size(), 1u);
  EXPECT_LE(shadowed[0]->measured, 10.0 + 1e-6);
  EXPECT_GT(shadowed[0]->measured, 5.0);
  EXPECT_LT(std::hypot(shadowed[0]->position_mm.x(), shadowed[0]->position_mm.y()), 5.0 + 1e-6);
  // The cap's own rim is a vertical wall that the sheet does reach: a draft finding, not a shadow.
  EXPECT_EQ(of_kind(findings, "draft").size(), 1u);
}

TEST(Formability, VerticalWallIsFlaggedTenDegreeDraftIsNot)
{
  const std::vector<FormabilityFinding> box =
      check_formability(make_block_with_dents(30.0, 20.0, 10.0, {}), paper_machine());
  const auto walls = of_kind(box, "draft");
  ASSERT_EQ(walls.size(), 1u);  // the four walls share their corner edges: one region
  EXPECT_EQ(walls[0]->severity, FindingSeverity::warning);
  EXPECT_NEAR(walls[0]->measured, 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(walls[0]->threshold, 3.0);
  EXPECT_NEAR(walls[0]->area_mm2, 2.0 * (30.0 + 20.0) * 10.0, 1e-6);
  EXPECT_TRUE(of_kind(box, "undercut").empty());
  EXPECT_TRUE(of_kind(box, "shadowed").empty());

  // A square frustum whose faces lean 10 degrees: apothem shrinks by 10 * tan(10 deg) over 10 mm.
  const double apothem_step = 10.0 * std::tan(10.0 * std::numbers::pi / 180.0);
  const double to_radius = std::sqrt(2.0);
  const std::vector<FormabilityFinding> drafted = check_formability(
      lathe({{15.0 * to_radius, 0.0}, {(15.0 - apothem_step) * to_radius, 10.0}}, 4), paper_machine());
  EXPECT_TRUE(drafted.empty()) << drafted.front().message;
}

TEST(Formability, MinimumDraftComesFromTheMachine)
{
  MachineProfile strict = paper_machine();
  strict.formability.min_draft_deg = 25.0;
  // The paper's cone has 18.4 degrees of draft: fine at 3, flagged at 25.
  const auto findings = check_formability(make_truncated_cone(), strict);
  const auto walls = of_kind(findings, "draft");
  ASSERT_EQ(walls.size(), 1u);
  EXPECT_NEAR(walls[0]->measured, std::atan(10.0 / 30.0) * 180.0 / std::numbers::pi, 0.1);
  EXPECT_EQ(walls[0]->rule, "walls need draft >= 25 deg");
}

TEST(Formability, TooWideOrTooTallIsAnErrorNearTheEdgeAWarning)
{
  const auto wide =
      check_formability(make_block_with_dents(120.0, 30.0, 10.0, {}, big_machine()), paper_machine());
  ASSERT_NE(first_error(wide), nullptr);
  EXPECT_EQ(first_error(wide)->kind, "working_area");
  EXPECT_DOUBLE_EQ(first_error(wide)->measured, 120.0);
  EXPECT_DOUBLE_EQ(first_error(wide)->threshold, 110.0);
  EXPECT_NE(first_error(wide)->message.find("larger than the working area 110 x 110 mm"), std::string::npos);
  EXPECT_EQ(&wide.front(), first_error(wide));  // errors come first

  const auto tall =
      check_formability(make_truncated_cone(60.0, 10.0, 20.0, 64, big_machine()), paper_machine());
  ASSERT_NE(first_error(tall), nullptr);
  EXPECT_EQ(first_error(tall)->kind, "draw_depth");
  EXPECT_DOUBLE_EQ(first_error(tall)->measured, 60.0);

  const auto near_edge = check_formability(make_block_with_dents(104.0, 30.0, 10.0, {}), paper_machine());
  EXPECT_EQ(first_error(near_edge), nullptr);
  const auto margin = of_kind(near_edge, "clamp_margin");
  ASSERT_EQ(margin.size(), 1u);
  EXPECT_EQ(margin[0]->severity, FindingSeverity::warning);
  EXPECT_DOUBLE_EQ(margin[0]->measured, 3.0);
  EXPECT_DOUBLE_EQ(margin[0]->threshold, 5.0);
}

TEST(Formability, PositionsAreInModelCoordinates)
{
  // The inverted cone loaded in cm: positions in the model's units, 1/10 of the machine's mm.
  const Mold mm = make_truncated_cone(20.0, 15.0, 8.0, 64);
  Positions3 v = mm.vertices_mm / 10.0;
  MoldLoadOptions cm;
  cm.units = "cm";
  const Mold mold = place_mold(v, mm.faces, cm, paper_machine(), "cone-cm");
  const auto findings = check_formability(mold, paper_machine());
  const auto undercuts = of_kind(findings, "undercut");
  ASSERT_EQ(undercuts.size(), 1u);
  EXPECT_TRUE(undercuts[0]->position_model.isApprox(undercuts[0]->position_mm / 10.0, 1e-9));
}

/// CPU seconds this thread has used: unlike the wall clock, a loaded shared machine does not stretch it.
double thread_cpu_seconds()
{
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

TEST(Formability, ChecksGrowLinearlyUpToAHundredThousandTriangles)
{
  // The same block at two resolutions, 4x apart in triangles. The checks are linear but for a sort: the
  // CPU time grows about 4x (4.6x for n log n); a quadratic step would make it 16x. A ratio, not a
  // bound in seconds, so a loaded machine or a sanitizer build (which slow both runs) does not fail it;
  // the time itself is a figure for docs/formability.md, not a test.
  const auto block = [](double edge_mm) {
    return make_block_with_dents(100.0, 100.0, 20.0, {{-20.0, -20.0, 12.0, 4.0}, {25.0, 10.0, 8.0, 3.0}},
                                 paper_machine(), edge_mm);
  };
  const Mold coarse = block(0.9);
  const Mold fine = block(0.45);
  ASSERT_GE(fine.faces.rows(), 95000);
  const double faces_ratio =
      static_cast<double>(fine.faces.rows()) / static_cast<double>(coarse.faces.rows());
  ASSERT_GT(faces_ratio, 3.5);
  const auto cpu_seconds_of = [](const Mold& mold, std::vector<FormabilityFinding>& findings) {
    double best = 1e9;  // the least of three: a preempted run only adds
    for (int run = 0; run < 3; ++run) {
      const double started = thread_cpu_seconds();
      findings = check_formability(mold, paper_machine());
      best = std::min(best, thread_cpu_seconds() - started);
    }
    return best;
  };
  std::vector<FormabilityFinding> coarse_findings;
  std::vector<FormabilityFinding> findings;
  const double coarse_seconds = cpu_seconds_of(coarse, coarse_findings);
  const double seconds = cpu_seconds_of(fine, findings);
  std::printf(
      "check_formability: %ld triangles in %.3f CPU s, %ld in %.3f CPU s (x%.1f for x%.1f triangles)\n",
      static_cast<long>(coarse.faces.rows()), coarse_seconds, static_cast<long>(fine.faces.rows()), seconds,
      seconds / coarse_seconds, faces_ratio);
  EXPECT_LT(seconds / coarse_seconds, 2.0 * faces_ratio);
  for (const auto* found : {&coarse_findings, &findings}) {
    EXPECT_EQ(of_kind(*found, "draft").size(), 1u);  // the vertical walls; the dents are fine
    EXPECT_TRUE(of_kind(*found, "undercut").empty());
    EXPECT_TRUE(of_kind(*found, "shadowed").empty());
  }
}

TEST(Formability, TwoTallPostsCloseTogetherAreANarrowGap)
{
  const auto close_findings = check_formability(two_posts(3.0, 12.0), paper_machine());
  const auto close = of_kind(close_findings, "narrow_gap");
  ASSERT_EQ(close.size(), 1u);
  EXPECT_EQ(close[0]->severity, FindingSeverity::warning);
  EXPECT_NEAR(close[0]->measured, 3.0, 0.3);     // the slot's width
  EXPECT_NEAR(close[0]->threshold, 12.0, 1e-6);  // its depth
  EXPECT_NEAR(close[0]->position_mm.x(), 0.0, 1.6);
  EXPECT_NEAR(close[0]->position_mm.z(), 2.0, 1e-6);
  // Far apart and low: no gap finding. Nor on the cone, the mushroom or a dented block.
  EXPECT_EQ(count_of_kind(check_formability(two_posts(10.0, 5.0), paper_machine()), "narrow_gap"), 0u);
  EXPECT_EQ(count_of_kind(check_formability(make_truncated_cone(), paper_machine()), "narrow_gap"), 0u);
  EXPECT_EQ(count_of_kind(check_formability(lathe({{5.0, 0.0}, {5.0, 10.0}, {15.0, 10.0}, {15.0, 15.0}}, 48),
                                            paper_machine()),
                          "narrow_gap"),
            0u);
  EXPECT_EQ(count_of_kind(check_formability(make_block_with_dents(30.0, 30.0, 10.0, {{0.0, 0.0, 6.0, 2.0}}),
                                            paper_machine()),
                          "narrow_gap"),
            0u);
}

TEST(Formability, MachineProfileReadsTheOptionalFormabilityObject)
{
  const std::string base = R"({
  "schema": 1, "name": "m",
  "working_area_x_mm": 40.0, "working_area_y_mm": 40.0, "sheet_x_mm": 50.0, "sheet_y_mm": 50.0,
  "sheet_start_height_mm": 20.0, "max_draw_depth_mm": 15.0, "max_pressure_pa": 80000.0,
  "plate_hole_pitch_mm": 10.0, "plate_hole_diameter_mm": 2.0, "vent_opening_mm": 1.0,
  "vent_channel_mm": 3.0, "vent_channel_depth_mm": 3.0, "vent_flow_cm3_per_s": 100.0)";
  const MachineProfile plain = parse_machine_profile(base + "}", "m.json");
  EXPECT_DOUBLE_EQ(plain.formability.min_draft_deg, 3.0);
  EXPECT_DOUBLE_EQ(plain.formability.clamp_margin_mm, 5.0);
  const MachineProfile set = parse_machine_profile(
      base + R"(, "formability": {"min_draft_deg": 5.0, "clamp_margin_mm": 8.0}})", "m.json");
  EXPECT_DOUBLE_EQ(set.formability.min_draft_deg, 5.0);
  EXPECT_DOUBLE_EQ(set.formability.clamp_margin_mm, 8.0);
  for (const char* bad : {R"(, "formability": {"min_draft_deg": 95.0, "clamp_margin_mm": 8.0}})",
                          R"(, "formability": {"min_draft_deg": 5.0, "clamp_margin_mm": 30.0}})",
                          R"(, "formability": {"min_draft_deg": 5.0}})",
                          R"(, "formability": {"min_draft_deg": 5.0, "clamp_margin_mm": 8.0, "x": 1}})"}) {
    EXPECT_THROW((void)parse_machine_profile(base + bad, "m.json"), InputError) << bad;
  }
}

using Process = testing::CliRun;

Process run_cli(const std::string& arguments)
{
  return testing::run_sim_cli(arguments);
}

TEST(FormabilityCli, CheckWritesTheJsonAndExitsByTheWorstFinding)
{
  const test_meshes::TempDir dir;
  const fs::path cone = dir.path() / "cone.stl";
  const fs::path wide = dir.path() / "wide.stl";
  write_stl(make_truncated_cone(), cone, false);
  write_stl(make_block_with_dents(120.0, 30.0, 10.0, {}, big_machine()), wide, false);

  const Process ok = run_cli("check " + cone.string() + " --out " + (dir.path() / "ok").string());
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  std::ifstream in(dir.path() / "ok" / "formability.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["machine"], "paper-former");
  EXPECT_EQ(j["counts"]["error"], 0);
  EXPECT_TRUE(j["findings"].empty());
  EXPECT_DOUBLE_EQ(j["rules"]["min_draft_deg"].get<double>(), 3.0);

  const Process bad = run_cli("check " + wide.string() + " --out " + (dir.path() / "wide").string());
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("larger than the working area"), std::string::npos) << bad.output;
  std::ifstream wide_in(dir.path() / "wide" / "formability.json");
  const nlohmann::json w = nlohmann::json::parse(wide_in);
  EXPECT_EQ(w["findings"][0]["kind"], "working_area");
  EXPECT_EQ(w["findings"][0]["severity"], "error");
  EXPECT_EQ(w["findings"][0]["position_model"].size(), 3u);
  // With --fit-mm the same file fits.
  const Process fitted =
      run_cli("check " + wide.string() + " --fit-mm 80 --out " + (dir.path() / "fitted").string());
  EXPECT_EQ(fitted.exit_code, 0) << fitted.output;

  const Process missing =
      run_cli("check " + (dir.path() / "absent.stl").string() + " --out " + (dir.path() / "never").string());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_EQ(std::count(missing.output.begin(), missing.output.end(), '\n'), 1) << missing.output;
  EXPECT_FALSE(fs::exists(dir.path() / "never" / "formability.json"));
}

TEST(FormabilityPlan, AnErrorFindingStopsThePlanAfterWritingTheFindings)
{
  const test_meshes::TempDir dir;
  const fs::path wide = dir.path() / "wide.stl";
  write_stl(make_block_with_dents(120.0, 30.0, 10.0, {}, big_machine()), wide, false);
  PlanRequest r;
  r.model_path = wide;
  r.out_dir = dir.path() / "out";
  try {
    (void)run_plan(r);
    ADD_FAILURE() << "the plan ran";
  } catch (const FormabilityError& e) {
    EXPECT_NE(std::string(e.what()).find("larger than the working area 110 x 110 mm of machine paper-former"),
              std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(fs::exists(dir.path() / "out" / "formability.json"));
  EXPECT_FALSE(fs::exists(dir.path() / "out" / "summary.json"));

  const Process cli = run_cli("plan " + wide.string() + " --quiet --out " + (dir.path() / "cli").string());
  EXPECT_EQ(cli.exit_code, 1) << cli.output;
  EXPECT_EQ(std::count(cli.output.begin(), cli.output.end(), '\n'), 1) << cli.output;
}

}  // namespace
}  // namespace thermoform::sim
