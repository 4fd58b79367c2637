#include "thermoform/daemon_core/sim_planner.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/plan.hpp"
#include "thermoform/sim/profile_loader.hpp"

namespace thermoform::daemon_core {

SimPlanner::SimPlanner(std::filesystem::path profiles_dir) : profiles_dir_(std::move(profiles_dir)) {}

MaterialInfo SimPlanner::material(const std::string& name)
{
  const auto profile = sim::resolve_material(name, profiles_dir_);
  return MaterialInfo{profile.content_hash, HeatRecipe{profile.heat_seconds, profile.transfer_limit_seconds,
                                                       profile.vacuum_hold_seconds}};
}

namespace {

sim::PlanRequest plan_request(const JobRecord& job, const std::filesystem::path& out_dir,
                              const std::filesystem::path& profiles_dir)
{
  sim::PlanRequest request;
  request.model_path = job.spec.model;
  request.material = job.spec.material;
  request.machine = job.spec.machine;
  request.out_dir = out_dir;
  request.config_dir = profiles_dir;
  for (const auto& [key, value] : job.spec.plan.items()) {
    auto number = [&, &key = key, &value = value]() {
      if (!value.is_number()) {
        throw sim::InputError(fmt::format("job.plan.{}: expected a number", key));
      }
      return value.get<double>();
    };
    auto text = [&, &key = key, &value = value]() {
      if (!value.is_string()) {
        throw sim::InputError(fmt::format("job.plan.{}: expected a string", key));
      }
      return value.get<std::string>();
    };
    if (key == "units") {
      request.load.units = text();
    } else if (key == "fit_mm") {
      request.load.fit_mm = number();
    } else if (key == "up") {
      const auto up = text();
      if (up != "z" && up != "y") {
        throw sim::InputError("job.plan.up: expected \"z\" or \"y\"");
      }
      request.load.up = up[0];
    } else if (key == "max_triangle_area_mm2") {
      request.max_triangle_area_mm2 = number();
    } else if (key == "loading_step_mm") {
      request.settings.loading_step_mm = number();
    } else if (key == "pressure_ramp_steps") {
      request.settings.pressure_ramp_steps = static_cast<int>(number());
    } else if (key == "max_hold_steps") {
      request.settings.max_hold_steps = static_cast<int>(number());
    } else {
      throw sim::InputError(fmt::format(
          "job.plan.{}: unknown option (units, fit_mm, up, max_triangle_area_mm2, loading_step_mm, "
          "pressure_ramp_steps, max_hold_steps)",
          key));
    }
  }
  return request;
}

}  // namespace

void SimPlanner::check_plan_options(const JobRecord& job)
{
  (void)plan_request(job, {}, profiles_dir_);
  (void)sim::resolve_machine(job.spec.machine, profiles_dir_);
}

PlanOutcome SimPlanner::plan(const JobRecord& job, const std::filesystem::path& out_dir,
                             const std::function<void(double, const std::string&)>& progress,
                             const std::atomic<bool>& cancel)
{
  const auto request = plan_request(job, out_dir, profiles_dir_);
  sim::PlanReport report;
  try {
    report = sim::run_plan(
        request, [&](double fraction, std::string_view stage) { progress(fraction, std::string(stage)); },
        &cancel);
  } catch (const sim::Cancelled&) {
    throw std::runtime_error("cancelled");
  }
  PlanOutcome outcome;
  outcome.material_hash = report.material.content_hash;
  outcome.outputs["summary"] = report.summary_path.string();
  outcome.outputs["formed_sheet"] = report.sheet_path.string();
  // The plan's report is its summary; the rest are what the user takes to the printers.
  outcome.outputs["report"] = report.summary_path.string();
  for (const auto& [key, name] :
       {std::pair{"pattern_pdf", "pattern.pdf"}, std::pair{"pattern_png", "pattern.png"},
        std::pair{"vented_model", "vented_model.stl"}, std::pair{"vents", "vents.json"},
        std::pair{"air_pockets", "air_pockets.json"}, std::pair{"stretch_map", "stretch_map.png"},
        std::pair{"vents_preview", "vents_preview.png"}}) {
    if (std::filesystem::exists(out_dir / name)) {
      outcome.outputs[key] = (out_dir / name).string();
    }
  }
  return outcome;
}

}  // namespace thermoform::daemon_core
