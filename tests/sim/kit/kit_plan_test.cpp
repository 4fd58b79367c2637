// The kit inside a plan (on by default, --no-kit) and the kit-plate command, on a small machine.
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/plan.hpp"

#include "mesh/mold_loader.hpp"
#include "mesh/mold_shapes.hpp"
#include "support/mold_test_meshes.hpp"
#include "support/sim_cli.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

const char* small_machine_json = R"({
  "schema": 1, "name": "test-small",
  "working_area_x_mm": 40.0, "working_area_y_mm": 40.0, "sheet_x_mm": 50.0, "sheet_y_mm": 50.0,
  "sheet_start_height_mm": 20.0, "max_draw_depth_mm": 15.0, "max_pressure_pa": 80000.0,
  "plate_hole_pitch_mm": 10.0, "plate_hole_diameter_mm": 2.0, "vent_opening_mm": 1.0,
  "vent_channel_mm": 3.0, "vent_channel_depth_mm": 3.0, "vent_flow_cm3_per_s": 100.0,
  "kit": {"container_x_mm": 48.0, "container_y_mm": 48.0, "plate_thickness_mm": 4.0, "pin_length_mm": 3.0,
          "fit_clearance_mm": 0.2, "spacer_height_mm": 5.0}
})";

std::string read_file(const fs::path& path)
{
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

int run_cli(const std::string& arguments, std::string& output)
{
  const testing::CliRun run = testing::run_sim_cli(arguments);
  output += run.output;
  return run.exit_code;
}

struct KitPlan : ::testing::Test {
  test_meshes::TempDir dir;
  fs::path config;
  fs::path model;
  void SetUp() override
  {
    config = dir.path() / "config";
    dir.write("config/machines/test-small.json", small_machine_json);
    fs::copy(fs::path(THERMOFORM_SOURCE_DIR) / "config" / "materials", config / "materials");
    MachineProfile machine;
    machine.working_area_x_mm = 40.0;
    machine.working_area_y_mm = 40.0;
    model = dir.path() / "cone.stl";
    write_stl(make_truncated_cone(8.0, 10.0, 14.0, 48, machine), model, false);
  }
  [[nodiscard]] PlanRequest request(const std::string& out, bool kit) const
  {
    PlanRequest r;
    r.model_path = model;
    r.options.machine = "test-small";
    r.config_dir = config;
    r.options.max_triangle_area_mm2 = 4.0;
    r.options.kit = kit;
    r.out_dir = dir.path() / out;
    return r;
  }
};

TEST_F(KitPlan, ThePlanWritesTheKitAndTheSameOutputsOtherwise)
{
  const PlanReport with_kit = run_plan(request("kit", true));
  const PlanReport without = run_plan(request("plain", false));
  const fs::path out = dir.path() / "kit";
  for (const char* name :
       {"kit/plate.stl", "kit/spacer.stl", "kit/kit.3mf", "kit/assembly.png", "vented_model.stl"}) {
    EXPECT_TRUE(fs::exists(out / name)) << name;
  }
  EXPECT_FALSE(fs::exists(dir.path() / "plain" / "kit"));
  const nlohmann::json j = nlohmann::json::parse(read_file(out / "summary.json"));
  ASSERT_TRUE(j.contains("kit")) << j.dump(2);
  const nlohmann::json& kit = j["kit"];
  EXPECT_TRUE(kit["written"].get<bool>()) << kit.dump();
  EXPECT_EQ(kit["pins"].size(), 2u);
  EXPECT_EQ(kit["spacer_height_mm"], 5.0);
  EXPECT_NEAR(kit["clearances"]["pin_diameter_mm"].get<double>(), 1.8, 1e-12);
  EXPECT_NEAR(kit["plate"]["x_mm"].get<double>(), 47.8, 1e-12);
  EXPECT_TRUE(j["stage_seconds"].contains("kit"));
  // Everything but the kit is as without it: the summary (no timings) and the pattern, byte for byte.
  nlohmann::json a = nlohmann::json::parse(summary_json(with_kit, false));
  nlohmann::json b = nlohmann::json::parse(summary_json(without, false));
  a.erase("kit");
  a["inputs"].erase("model");
  b["inputs"].erase("model");
  EXPECT_EQ(a.dump(2), b.dump(2));
  EXPECT_EQ(read_file(out / "pattern.png"), read_file(dir.path() / "plain" / "pattern.png"));
  EXPECT_EQ(read_file(out / "vents.json"), read_file(dir.path() / "plain" / "vents.json"));
  // A second run over the first replaces its kit; --no-kit over it removes it.
  (void)run_plan(request("kit", true));
  EXPECT_TRUE(fs::exists(out / "kit" / "kit.3mf"));
  (void)run_plan(request("kit", false));
  EXPECT_FALSE(fs::exists(out / "kit"));
}

TEST_F(KitPlan, KitPlateCommandWritesThePlateOrFailsInOneLine)
{
  std::string output;
  const fs::path plate = dir.path() / "plate.stl";
  EXPECT_EQ(
      run_cli("kit-plate --machine test-small --config-dir " + config.string() + " --out " + plate.string(),
              output),
      0)
      << output;
  EXPECT_TRUE(fs::exists(plate));
  EXPECT_NE(output.find("47.8 x 47.8 x 4 mm"), std::string::npos) << output;
  output.clear();
  EXPECT_EQ(
      run_cli("kit-plate --machine no-such --config-dir " + config.string() + " --out " + plate.string(),
              output),
      2);
  EXPECT_EQ(std::count(output.begin(), output.end(), '\n'), 1) << output;
  EXPECT_NE(output.find("no-such"), std::string::npos) << output;
}

}  // namespace
}  // namespace thermoform::sim
