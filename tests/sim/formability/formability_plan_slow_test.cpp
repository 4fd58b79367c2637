// The simulation's formability findings from whole plans over generated molds: where the sheet thins,
// bridges, folds and traps air, and that the paper's cone raises none of it.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "thermoform/sim/formability.hpp"
#include "thermoform/sim/plan.hpp"

#include "mesh/mold_loader.hpp"
#include "mesh/mold_shapes.hpp"
#include "support/formability_molds.hpp"
#include "support/mold_test_meshes.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

/// Plans `mold` (written as STL) without the kit and returns the report.
PlanReport plan_of(const Mold& mold, const fs::path& dir)
{
  fs::create_directories(dir);
  const fs::path model = dir / "model.stl";
  write_stl(mold, model, true);  // in the model's own frame, as a user's file is
  PlanRequest request;
  request.model_path = model;
  request.out_dir = dir / "out";
  request.options.kit = false;
  return run_plan(request);
}

std::vector<FormabilityFinding> of_kind(const PlanReport& report, const std::string& kind)
{
  std::vector<FormabilityFinding> out;
  for (const FormabilityFinding& f : report.formability) {
    if (f.kind == kind) {
      out.push_back(f);
    }
  }
  return out;
}

TEST(FormabilityPlan, PaperConeHasNoWarningsFromTheSimulation)
{
  const test_meshes::TempDir dir;
  const PlanReport report = plan_of(make_truncated_cone(), dir.path());
  for (const FormabilityFinding& f : report.formability) {
    EXPECT_EQ(f.severity, FindingSeverity::note) << f.message;
  }
  // The file the plan writes is the list it reports, with the simulation's rule in it.
  std::ifstream in(dir.path() / "out" / "formability.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["counts"]["warning"], 0);
  EXPECT_DOUBLE_EQ(j["rules"]["min_thickness_fraction"].get<double>(), 0.35);
  std::ifstream summary_in(dir.path() / "out" / "summary.json");
  EXPECT_EQ(nlohmann::json::parse(summary_in)["formability"]["warning"], 0);
}

TEST(FormabilityPlan, TwoTallPostsCloseTogetherAreBridgedBetweenThem)
{
  const test_meshes::TempDir dir;
  const PlanReport report = plan_of(testing::two_posts(3.0, 12.0), dir.path());
  // The check sees the slot; the simulation shows the sheet spanning it: the slot's walls (x = 8.5 and
  // 11.5 in the model, between the posts) are never reached.
  ASSERT_EQ(of_kind(report, "narrow_gap").size(), 1u);
  const auto unreached = of_kind(report, "unreached");
  ASSERT_FALSE(unreached.empty());
  int between = 0;
  for (const FormabilityFinding& f : unreached) {
    if (f.severity == FindingSeverity::warning && f.position_model.x() > 8.0 && f.position_model.x() < 12.0 &&
        f.position_model.z() > 2.0) {
      ++between;
      EXPECT_GT(f.measured, f.threshold);
      EXPECT_NE(f.message.find("bridges"), std::string::npos) << f.message;
    }
  }
  EXPECT_GE(between, 1);
  // Far apart and low, the sheet reaches everything.
  const test_meshes::TempDir far_dir;
  const PlanReport far = plan_of(testing::two_posts(10.0, 5.0), far_dir.path());
  EXPECT_TRUE(of_kind(far, "unreached").empty());
  EXPECT_TRUE(of_kind(far, "web").empty());
}

TEST(FormabilityPlan, DeepWellThinsTheSheetAtItsBottom)
{
  // A 12 mm well 10 mm deep in a 12 mm tall drum: the sheet drawn into it thins to about a quarter.
  const test_meshes::TempDir dir;
  const PlanReport report =
      plan_of(testing::lathe({{15.0, 0.0}, {15.0, 12.0}, {6.0, 12.0}, {6.0, 2.0}}, 64), dir.path());
  const auto thin = of_kind(report, "thin_sheet");
  ASSERT_EQ(thin.size(), 1u);
  EXPECT_EQ(thin[0].severity, FindingSeverity::warning);
  EXPECT_LT(thin[0].measured, thin[0].threshold);
  EXPECT_DOUBLE_EQ(thin[0].threshold, 0.35);  // 0.35 h0 of the 1 mm sheet
  EXPECT_LT(std::hypot(thin[0].position_model.x(), thin[0].position_model.y()), 3.0);  // at the well's axis
  EXPECT_LT(thin[0].position_model.z(), 12.0);                                         // inside the well
  // The same drum without the well: nothing thins.
  const test_meshes::TempDir flat_dir;
  const PlanReport flat = plan_of(testing::lathe({{15.0, 0.0}, {15.0, 12.0}}, 64), flat_dir.path());
  EXPECT_TRUE(of_kind(flat, "thin_sheet").empty());
}

/// `vents` as a vent file: DIR/vents.json's layout, positions in model coordinates.
fs::path write_vent_file(const fs::path& file, const std::vector<Eigen::Vector3d>& vents)
{
  nlohmann::json list = nlohmann::json::array();
  for (const Eigen::Vector3d& v : vents) {
    list.push_back({{"position", {v.x(), v.y(), v.z()}}});
  }
  std::ofstream(file) << nlohmann::json{{"coordinates", "model"}, {"vents", list}}.dump(2);
  return file;
}

TEST(FormabilityPlan, EditedVentsAreCheckedAgainstThePocketsAndCut)
{
  const std::vector<Dent> dents = {{-10.0, 0.0, 5.0, 2.0}, {10.0, 0.0, 5.0, 2.0}};
  const Mold block = make_block_with_dents(40.0, 20.0, 10.0, dents);
  const test_meshes::TempDir dir;
  const PlanReport placed = plan_of(block, dir.path() / "placed");
  EXPECT_TRUE(of_kind(placed, "unvented_pocket").empty());
  // The plan's own vents.json, edited: the vent of the dent at x < 0 moved onto the flat top.
  std::ifstream in(dir.path() / "placed" / "out" / "vents.json");
  nlohmann::json vents = nlohmann::json::parse(in);
  ASSERT_EQ(vents["vents"].size(), 2u);
  for (auto& v : vents["vents"]) {
    if (v["position_machine_mm"][0].get<double>() < 0.0) {
      const Eigen::Vector3d top = block.placement.to_model(Eigen::Vector3d(-17.0, 8.0, 10.0));
      v["position"] = {top.x(), top.y(), top.z()};
    }
  }
  const fs::path moved = dir.path() / "moved.json";
  std::ofstream(moved) << vents.dump(2);

  PlanRequest request;
  request.model_path = dir.path() / "placed" / "model.stl";
  request.out_dir = dir.path() / "moved";
  request.options.kit = false;
  request.options.vents_file = moved.string();
  const PlanReport report = run_plan(request);
  const auto unvented = of_kind(report, "unvented_pocket");
  ASSERT_EQ(unvented.size(), 1u);
  EXPECT_LT(unvented[0].position_mm.x(), 0.0) << unvented[0].message;  // the dent whose vent moved
  ASSERT_TRUE(report.post_forming);
  EXPECT_EQ(report.post_forming->vent_count, 2);  // both are cut, the moved one drains nothing
  EXPECT_TRUE(std::any_of(report.warnings.begin(), report.warnings.end(), [](const std::string& w) {
    return w.find("drains nothing") != std::string::npos;
  }));

  // Every vent removed: both dents' pockets are unvented.
  request.out_dir = dir.path() / "none";
  request.options.vents_file = write_vent_file(dir.path() / "none.json", {}).string();
  const PlanReport none = run_plan(request);
  const auto both = of_kind(none, "unvented_pocket");
  ASSERT_EQ(both.size(), 2u);
  EXPECT_LT(both[0].position_mm.x() * both[1].position_mm.x(), 0.0);  // one under each dent
  for (const FormabilityFinding& f : both) {
    EXPECT_NEAR(std::abs(f.position_mm.x()), 10.0, 2.5) << f.message;
    EXPECT_GT(f.measured, 1.0);  // mm3 of trapped air
  }
}

}  // namespace
}  // namespace thermoform::sim
