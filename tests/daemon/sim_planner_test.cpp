#include "thermoform/daemon_core/sim_planner.hpp"

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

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
