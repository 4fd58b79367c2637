#include "thermoform/sim/plan_options.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

namespace {

using namespace thermoform::sim;

std::string apply_error(const nlohmann::json& plan)
{
  PlanOptions options;
  try {
    apply_plan_json(options, plan);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string validate_error(const PlanOptions& options, PlanOptionNaming naming)
{
  try {
    validate_plan_options(options, naming);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

int fields_set(const PlanOptionSpec& row)
{
  return (row.number != nullptr) + (row.optional_number != nullptr) + (row.integer != nullptr) +
         (row.text != nullptr) + (row.optional_text != nullptr) + (row.flag != nullptr);
}

}  // namespace

TEST(PlanOptionTable, EveryRowHasOneFieldOfItsTypeAndUniqueNames)
{
  std::set<std::string_view> cli;
  std::set<std::string_view> keys;
  for (const PlanOptionSpec& row : plan_option_table()) {
    EXPECT_EQ(fields_set(row), 1) << row.cli;
    EXPECT_TRUE(cli.insert(row.cli).second) << row.cli << " twice";
    EXPECT_EQ(row.cli.rfind("--", 0), 0u) << row.cli;
    if (!row.json_key.empty()) {
      EXPECT_TRUE(keys.insert(row.json_key).second) << row.json_key << " twice";
    }
    switch (row.type) {
      case PlanOptionType::number:
        EXPECT_TRUE(row.number != nullptr || row.optional_number != nullptr) << row.cli;
        break;
      case PlanOptionType::integer:
        EXPECT_NE(row.integer, nullptr) << row.cli;
        break;
      case PlanOptionType::text:
        EXPECT_TRUE(row.text != nullptr || row.optional_text != nullptr) << row.cli;
        break;
      case PlanOptionType::flag:
        EXPECT_NE(row.flag, nullptr) << row.cli;
        break;
    }
  }
  // The job's own fields carry these; everything else must be sayable in a job's plan object.
  const std::vector<std::string_view> job_fields = {"--material", "--machine", "--texture", "--vents-file"};
  for (std::string_view job_field : job_fields) {
    EXPECT_TRUE(cli.contains(job_field)) << job_field;
  }
  EXPECT_EQ(keys.size() + job_fields.size(), cli.size());
}

TEST(PlanOptionTable, TheDefaultsAreValid)
{
  EXPECT_EQ(validate_error(PlanOptions{}, PlanOptionNaming::command_line), "");
}

TEST(PlanOptionTable, UnitsAndUpStayUnsetUnlessGiven)
{
  // Unset, the model format's own convention applies (glTF: m, y); docs/sim-inputs.md.
  PlanOptions o;
  apply_plan_json(o, nlohmann::json::object());
  EXPECT_FALSE(o.units.has_value());
  EXPECT_FALSE(o.up.has_value());
  apply_plan_json(o, {{"up", "z"}});
  EXPECT_EQ(o.up, "z");
  EXPECT_FALSE(o.units.has_value());
  o.up = "x";
  EXPECT_EQ(validate_error(o, PlanOptionNaming::job), "job.plan.up: must be one of z, y, got 'x'");
}

TEST(PlanOptionTable, JsonSetsEveryKeyedOption)
{
  const nlohmann::json plan = {{"units", "in"},
                               {"fit_mm", 42.0},
                               {"up", "y"},
                               {"max_triangle_area_mm2", 3.5},
                               {"bending_stiffness_n_mm", 0.02},
                               {"membrane", "paper"},
                               {"residual_stiffness", 0.003},
                               {"loading_step_mm", 1.25},
                               {"pressure_ramp_steps", 7},
                               {"max_hold_steps", 11},
                               {"vent_threshold_mm3", 4.0},
                               {"vents", false},
                               {"color", "#102030"},
                               {"grid_texture", true},
                               {"dpi", 600},
                               {"color_compensation", false},
                               {"kit", false}};
  int keyed = 0;
  for (const PlanOptionSpec& row : plan_option_table()) {
    keyed += row.json_key.empty() ? 0 : 1;
  }
  ASSERT_EQ(static_cast<int>(plan.size()), keyed) << "the test names every plan key once";
  PlanOptions o;
  apply_plan_json(o, plan);
  EXPECT_EQ(o.units, "in");
  EXPECT_EQ(o.fit_mm, 42.0);
  EXPECT_EQ(o.up, "y");
  EXPECT_EQ(o.max_triangle_area_mm2, 3.5);
  EXPECT_EQ(o.bending_stiffness_n_mm, 0.02);
  EXPECT_EQ(o.membrane, "paper");
  EXPECT_EQ(o.residual_stiffness, 0.003);
  EXPECT_EQ(o.loading_step_mm, 1.25);
  EXPECT_EQ(o.pressure_ramp_steps, 7);
  EXPECT_EQ(o.max_hold_steps, 11);
  EXPECT_EQ(o.vent_threshold_mm3, 4.0);
  EXPECT_FALSE(o.vents);
  EXPECT_EQ(o.color, "#102030");
  EXPECT_TRUE(o.grid_texture);
  EXPECT_EQ(o.dpi, 600.0);
  EXPECT_FALSE(o.color_compensation);
  EXPECT_FALSE(o.kit);
  EXPECT_EQ(o.material, "pe-1mm") << "a plan object does not touch the job's own fields";
}

TEST(PlanOptionTable, ErrorsNameTheOptionTheWayTheUserWroteIt)
{
  PlanOptions o;
  o.dpi = 5;
  EXPECT_EQ(validate_error(o, PlanOptionNaming::command_line), "--dpi: must be in [10, 2400], got 5");
  EXPECT_EQ(validate_error(o, PlanOptionNaming::job), "job.plan.dpi: must be in [10, 2400], got 5");
  o = {};
  o.vent_threshold_mm3 = -1;
  EXPECT_EQ(validate_error(o, PlanOptionNaming::command_line), "--vent-threshold-mm3: must be >= 0, got -1");
  o = {};
  o.units = "furlong";
  EXPECT_EQ(validate_error(o, PlanOptionNaming::command_line),
            "--units: must be one of mm, cm, m, in, got 'furlong'");
  o = {};
  o.fit_mm = 0.0;
  EXPECT_EQ(validate_error(o, PlanOptionNaming::job), "job.plan.fit_mm: must be > 0, got 0");
  o = {};
  o.bending_stiffness_n_mm = std::nan("");
  EXPECT_EQ(validate_error(o, PlanOptionNaming::command_line), "--bending-stiffness: must be >= 0, got nan");
  o = {};
  o.residual_stiffness = 1.5;
  EXPECT_EQ(validate_error(o, PlanOptionNaming::job),
            "job.plan.residual_stiffness: must be in [0, 1], got 1.5");
  o = {};
  o.color = "blue";
  EXPECT_EQ(validate_error(o, PlanOptionNaming::command_line).rfind("--color", 0), 0u);
}

// Other commands (bench) check a model number the plan's way: the same range, the same words.
TEST(PlanOptionTable, ANumberOptionsProblemIsTheOneValidationGivesWithoutItsName)
{
  EXPECT_EQ(plan_number_problem("--residual-stiffness", 0.5), "");
  EXPECT_EQ(plan_number_problem("--residual-stiffness", std::nan("")), "must be in [0, 1], got nan");
  EXPECT_EQ(plan_number_problem("--bending-stiffness", -1.0), "must be >= 0, got -1");
  PlanOptions o;
  o.residual_stiffness = std::nan("");
  EXPECT_EQ(validate_error(o, PlanOptionNaming::command_line),
            "--residual-stiffness: " + plan_number_problem("--residual-stiffness", std::nan("")));
  EXPECT_THROW((void)plan_number_problem("--membrane", 1.0), std::logic_error) << "not a number option";
}

TEST(PlanOptionTable, JsonOfTheWrongShapeIsRefusedWithItsField)
{
  EXPECT_EQ(apply_error(nlohmann::json::array()), "job.plan: expected an object, got array");
  EXPECT_EQ(apply_error({{"dpi", "300"}}), "job.plan.dpi: expected a number, got string");
  EXPECT_EQ(apply_error({{"units", 1}}), "job.plan.units: expected a string, got number");
  EXPECT_EQ(apply_error({{"max_hold_steps", 2000}}),
            "job.plan.max_hold_steps: must be in [0, 1000], got 2000");
  EXPECT_EQ(apply_error({{"pressure_ramp_steps", 0}}),
            "job.plan.pressure_ramp_steps: must be in [1, 1000], got 0");
}

// The options the documentation lists are the table's: docs/jobs.md names every plan key.
TEST(PlanOptionTable, JobsDocumentationListsEveryPlanKey)
{
  std::ifstream in(std::filesystem::path(THERMOFORM_SOURCE_DIR) / "docs" / "jobs.md");
  ASSERT_TRUE(in) << "docs/jobs.md";
  const std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const PlanOptionSpec& row : plan_option_table()) {
    if (!row.json_key.empty()) {
      EXPECT_NE(doc.find("`" + std::string(row.json_key) + "`"), std::string::npos)
          << "docs/jobs.md does not list plan key " << row.json_key;
    }
  }
}
