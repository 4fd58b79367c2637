// `thermoform-sim check`: load, check, write DIR/formability.json. formability.json's layout is
// documented in docs/formability.md.

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <system_error>

#include "thermoform/sim/formability.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "formability/formability_picture.hpp"
#include "mesh/mold_loader.hpp"
#include "output/output_file.hpp"

namespace thermoform::sim {

namespace {

/// Four decimals are far below what the rules resolve and keep the file readable and stable.
double rounded(double value)
{
  return std::round(value * 1e4) / 1e4;
}

nlohmann::json vector_json(const Eigen::Vector3d& v)
{
  return nlohmann::json::array({rounded(v.x()), rounded(v.y()), rounded(v.z())});
}

}  // namespace

std::string formability_json(const Mold& mold, const MachineProfile& machine,
                             const std::vector<FormabilityFinding>& findings)
{
  nlohmann::json counts = {{"error", 0}, {"warning", 0}, {"note", 0}};
  nlohmann::json list = nlohmann::json::array();
  for (const FormabilityFinding& f : findings) {
    const std::string severity(base::name_of(f.severity));
    counts[severity] = counts[severity].get<int>() + 1;
    list.push_back({{"kind", f.kind},
                    {"severity", severity},
                    {"position_model", vector_json(f.position_model)},
                    {"position_mm", vector_json(f.position_mm)},
                    {"measured", rounded(f.measured)},
                    {"threshold", rounded(f.threshold)},
                    {"unit", f.unit},
                    {"rule", f.rule},
                    {"faces", f.faces},
                    {"area_mm2", rounded(f.area_mm2)},
                    {"message", f.message}});
  }
  const nlohmann::json doc = {{"schema", 1},
                              {"model", mold.source_path},
                              {"triangles", mold.faces.rows()},
                              {"machine", machine.name},
                              {"pull_direction", {0, 0, 1}},
                              {"rules",
                               {{"working_area_mm", {machine.working_area_x_mm, machine.working_area_y_mm}},
                                {"max_draw_depth_mm", machine.max_draw_depth_mm},
                                {"clamp_margin_mm", machine.formability.clamp_margin_mm},
                                {"min_draft_deg", machine.formability.min_draft_deg},
                                {"min_thickness_fraction", machine.formability.min_thickness_fraction}}},
                              {"counts", counts},
                              {"findings", list}};
  return doc.dump(2) + "\n";
}

CheckReport run_check(const CheckRequest& request)
{
  validate_plan_options(request.options, PlanOptionNaming::command_line);
  const std::filesystem::path config = request.config_dir.empty() ? default_config_dir() : request.config_dir;
  (void)resolve_material(request.options.material, config);  // the same profile errors as the plan
  CheckReport report;
  report.machine = resolve_machine(request.options.machine, config);
  MoldLoadOptions load = mold_load_options(request.options);
  load.check_machine_fit = false;  // the fit is a finding here, not an input error
  const Mold mold = load_mold(request.model_path, load, report.machine);
  report.mold_triangles = static_cast<int>(mold.faces.rows());

  const auto started = std::chrono::steady_clock::now();
  report.findings = check_formability(mold, report.machine);
  report.check_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  std::error_code ec;
  std::filesystem::create_directories(request.out_dir, ec);
  if (ec || !std::filesystem::is_directory(request.out_dir)) {
    throw InputError(request.out_dir.string() + ": cannot create the output directory (" + ec.message() +
                     ")");
  }
  report.json_path = request.out_dir / "formability.json";
  try {
    detail::write_text_file(report.json_path, formability_json(mold, report.machine, report.findings));
    report.png_path = request.out_dir / "formability.png";
    write_formability_png(report.png_path, mold, report.findings, request.model_path.filename().string());
  } catch (const std::runtime_error& e) {
    throw InputError(e.what());
  }
  return report;
}

}  // namespace thermoform::sim
