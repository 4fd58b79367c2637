#include "thermoform/daemon_core/sim_planner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>
#include <vector>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/formability.hpp"
#include "thermoform/sim/plan.hpp"
#include "thermoform/sim/plan_options.hpp"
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

/// The *.json files of dir, sorted (a missing directory has none).
std::vector<std::filesystem::path> profile_files(const std::filesystem::path& dir)
{
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".json" && entry.is_regular_file(ec)) {
      files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

/// The job's plan: its own fields, then its "plan" object read through the plan-option table, the
/// same one `thermoform-sim plan` takes its command line from.
sim::PlanRequest plan_request(const JobRecord& job, const std::filesystem::path& out_dir,
                              const std::filesystem::path& profiles_dir)
{
  sim::PlanRequest request;
  request.model_path = job.spec.model;
  request.out_dir = out_dir;
  request.config_dir = profiles_dir;
  request.options.material = job.spec.material;
  request.options.machine = job.spec.machine;
  request.options.texture = job.spec.texture;
  request.options.vents_file = job.spec.vents_file;
  sim::apply_plan_json(request.options, job.spec.plan, "job.plan");
  return request;
}

}  // namespace

ProfileCatalog SimPlanner::profiles()
{
  ProfileCatalog catalog;
  // Each file is loaded by the name a job would use, so the list holds exactly what a job may name.
  for (const auto& file : profile_files(profiles_dir_ / "materials")) {
    try {
      const auto m = sim::resolve_material(file.stem().string(), profiles_dir_);
      catalog.materials.push_back(MaterialSummary{
          file.stem().string(), m.thickness_mm,
          HeatRecipe{m.heat_seconds, m.transfer_limit_seconds, m.vacuum_hold_seconds}, m.content_hash});
    } catch (const std::exception& e) {
      catalog.problems.push_back({file.string(), e.what()});
    }
  }
  for (const auto& file : profile_files(profiles_dir_ / "machines")) {
    try {
      const auto m = sim::resolve_machine(file.stem().string(), profiles_dir_);
      catalog.machines.push_back(MachineSummary{file.stem().string(), m.working_area_x_mm,
                                                m.working_area_y_mm, m.sheet_x_mm, m.sheet_y_mm,
                                                m.max_draw_depth_mm});
    } catch (const std::exception& e) {
      catalog.problems.push_back({file.string(), e.what()});
    }
  }
  return catalog;
}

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
  outcome.outputs["formability"] = report.formability_path.string();
  outcome.findings = nlohmann::json::parse(
      sim::formability_json(report.mold, report.machine, report.formability))["findings"];
  for (const auto& [key, name] :
       {std::pair{"pattern_pdf", "pattern.pdf"}, std::pair{"pattern_png", "pattern.png"},
        std::pair{"vented_model", "vented_model.stl"}, std::pair{"vents", "vents.json"},
        std::pair{"air_pockets", "air_pockets.json"}, std::pair{"stretch_map", "stretch_map.png"},
        std::pair{"vents_preview", "vents_preview.png"}, std::pair{"formability_png", "formability.png"},
        std::pair{"preview", "preview.png"}, std::pair{"color_error", "color_error.png"},
        std::pair{"formed_glb", "formed.glb"}, std::pair{"kit_3mf", "kit/kit.3mf"},
        std::pair{"kit_plate", "kit/plate.stl"}, std::pair{"kit_spacer", "kit/spacer.stl"},
        std::pair{"kit_assembly", "kit/assembly.png"}}) {
    if (std::filesystem::exists(out_dir / name)) {
      outcome.outputs[key] = (out_dir / name).string();
    }
  }
  return outcome;
}

}  // namespace thermoform::daemon_core
