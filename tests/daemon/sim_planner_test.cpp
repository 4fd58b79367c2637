#include "thermoform/daemon_core/sim_planner.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/base/strict_json.hpp"
#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/profile_loader.hpp"

namespace {

using thermoform::daemon_core::JobRecord;
using thermoform::daemon_core::SimPlanner;

JobRecord job_with_plan(nlohmann::json plan)
{
  JobRecord job;
  job.spec.model = "model.stl";
  job.spec.material = "pe-1mm";
  job.spec.machine = "paper-former";
  job.spec.plan = std::move(plan);
  return job;
}

std::string plan_error(nlohmann::json plan)
{
  SimPlanner planner(std::filesystem::path(THERMOFORM_SOURCE_DIR) / "config");
  try {
    planner.check_plan_options(job_with_plan(std::move(plan)));
  } catch (const thermoform::sim::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// The job's plan object goes through the same option table as `thermoform-sim plan`'s command line,
// so options the daemon used not to know (dpi, membrane, vents, ...) are accepted and checked.
TEST(SimPlanner, AcceptsEveryCommandLineOptionInTheJobsPlanObject)
{
  EXPECT_EQ(plan_error({{"dpi", 150},
                        {"membrane", "paper"},
                        {"vents", false},
                        {"grid_texture", true},
                        {"color_compensation", false},
                        {"vent_threshold_mm3", 2.5},
                        {"bending_stiffness_n_mm", 0.01},
                        {"max_triangle_area_mm2", 4},
                        {"units", "cm"},
                        {"up", "y"},
                        {"fit_mm", 60},
                        {"loading_step_mm", 1.5},
                        {"pressure_ramp_steps", 8},
                        {"max_hold_steps", 10}}),
            "");
}

TEST(SimPlanner, NamesTheJobFieldOfABadPlanOption)
{
  EXPECT_EQ(plan_error({{"dpi", 5}}), "job.plan.dpi: must be in [10, 2400], got 5");
  EXPECT_EQ(plan_error({{"up", "x"}}), "job.plan.up: must be one of z, y, got 'x'");
  EXPECT_EQ(plan_error({{"vents", 1}}), "job.plan.vents: expected a boolean, got number");
  EXPECT_EQ(plan_error({{"membrane", "elastic"}}),
            "job.plan.membrane: must be one of relaxed, paper, got 'elastic'");
  EXPECT_EQ(plan_error({{"pressure_ramp_steps", 2.5}}),
            "job.plan.pressure_ramp_steps: expected an integer, got number");
  EXPECT_EQ(plan_error({{"loading_step_mm", 0}}), "job.plan.loading_step_mm: must be > 0, got 0");
  EXPECT_EQ(plan_error({{"max_triangle_area_mm2", -1}}),
            "job.plan.max_triangle_area_mm2: must be > 0, got -1");
  EXPECT_EQ(plan_error({{"color", "#12"}}).rfind("job.plan.color", 0), 0u) << plan_error({{"color", "#12"}});
  const std::string unknown = plan_error({{"grid_mm", 5}});
  EXPECT_EQ(unknown, "job.plan.grid_mm: unknown key");
}

TEST(SimPlanner, MaterialMachineAndTextureAreJobFieldsNotPlanKeys)
{
  EXPECT_EQ(plan_error({{"material", "pe-1mm"}}).rfind("job.plan.material: unknown key", 0), 0u);
  EXPECT_EQ(plan_error({{"texture", "t.png"}}).rfind("job.plan.texture: unknown key", 0), 0u);
}

// profiles.list's source: every profile file, loaded by the name a job would give, with its numbers; a
// file that does not load is listed as a problem, not dropped silently and not fatal.
TEST(SimPlanner, ProfilesListsEveryLoadableProfileAndNamesTheBrokenOnes)
{
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("tf_profiles_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "materials");
  fs::create_directories(dir / "machines");
  const fs::path config = fs::path(THERMOFORM_SOURCE_DIR) / "config";
  auto material = thermoform::base::read_json_file(config / "materials/pe-1mm.json");
  material["name"] = "slow-pe";
  material["heat_seconds"] = 123.0;
  material["thickness_mm"] = 0.75;
  std::ofstream(dir / "materials/slow-pe.json") << material.dump(2);
  std::ofstream(dir / "materials/broken.json") << R"({"schema": 1, "thickness_mm": -1})";
  std::ofstream(dir / "materials/notes.txt") << "not a profile";
  fs::copy(config / "machines/paper-former.json", dir / "machines/paper-former.json");

  const auto catalog = SimPlanner(dir).profiles();
  ASSERT_EQ(catalog.materials.size(), 1U);
  EXPECT_EQ(catalog.materials[0].name, "slow-pe");
  EXPECT_EQ(catalog.materials[0].recipe.heat_seconds, 123.0);
  EXPECT_EQ(catalog.materials[0].thickness_mm, 0.75);
  EXPECT_EQ(catalog.materials[0].content_hash,
            thermoform::sim::resolve_material("slow-pe", dir).content_hash);
  ASSERT_EQ(catalog.machines.size(), 1U);
  const auto machine = thermoform::sim::load_machine_profile(config / "machines/paper-former.json");
  EXPECT_EQ(catalog.machines[0].name, "paper-former");
  EXPECT_EQ(catalog.machines[0].working_area_x_mm, machine.working_area_x_mm);
  EXPECT_EQ(catalog.machines[0].max_draw_depth_mm, machine.max_draw_depth_mm);
  ASSERT_EQ(catalog.problems.size(), 1U);
  EXPECT_EQ(catalog.problems[0].file, (dir / "materials/broken.json").string());
  EXPECT_NE(catalog.problems[0].message.find("broken.json"), std::string::npos)
      << catalog.problems[0].message;
  fs::remove_all(dir);
}
