#include "thermoform/sim/plan.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <system_error>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/mold_distance.hpp"
#include "thermoform/sim/pattern_output.hpp"
#include "thermoform/sim/profile_loader.hpp"
#include "thermoform/sim/sheet_mesher.hpp"
#include "thermoform/sim/version.hpp"

#include "pattern_plan_json.hpp"

namespace thermoform::sim {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start)
{
  return std::chrono::duration<double>(Clock::now() - start).count();
}

nlohmann::json stage_json(const StageStats& s, bool with_timings)
{
  nlohmann::json j = {{"steps", s.steps},
                      {"newton_iterations", s.newton_iterations},
                      {"factorizations", s.factorizations},
                      {"max_residual_n", s.max_residual_n},
                      {"converged", s.converged},
                      {"distance_queries", s.distance_queries}};
  if (with_timings) {
    j["seconds"] = s.seconds;
  }
  return j;
}

}  // namespace

void load_plan_inputs(PlanReport& report)
{
  const fs::path config =
      report.request.config_dir.empty() ? default_config_dir() : report.request.config_dir;
  report.material = resolve_material(report.request.material, config);
  report.machine = resolve_machine(report.request.machine, config);
  report.mold = load_mold(report.request.model_path, report.request.load, report.machine);
  report.warnings.insert(report.warnings.end(), report.mold.notes.begin(), report.mold.notes.end());
}

SheetMesh mesh_plan_sheet(PlanReport& report)
{
  SheetMesh sheet = make_sheet_mesh(report.machine.working_area_x_mm, report.machine.working_area_y_mm,
                                    report.request.max_triangle_area_mm2);
  const MeshQuality quality = mesh_quality(sheet);
  report.sheet_vertices = static_cast<int>(sheet.rest_mm.rows());
  report.sheet_triangles = static_cast<int>(sheet.triangles.rows());
  report.clamped_vertices = static_cast<int>(std::count(sheet.clamped.begin(), sheet.clamped.end(), 1));
  report.sheet_min_angle_deg = quality.min_angle_deg;
  report.sheet_max_area_mm2 = quality.max_area_mm2;
  return sheet;
}

void simulate_plan(PlanReport& report, SheetMesh sheet, const ProgressCallback& progress,
                   const std::atomic<bool>* cancel)
{
  const MoldDistance target(report.mold);
  Simulation simulation(std::move(sheet), target, report.material, report.machine, report.request.settings);
  for (StepObserver* observer : report.request.observers) {
    simulation.add_observer(observer);
  }
  simulation.set_progress(progress);
  simulation.set_cancel(cancel);
  report.result = simulation.run();
  report.warnings.insert(report.warnings.end(), report.result.warnings.begin(), report.result.warnings.end());
}

std::string summary_json(const PlanReport& report, bool with_timings)
{
  const Placement& placement = report.mold.placement;
  nlohmann::json rotation = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) {
    rotation.push_back({placement.rotation(r, 0), placement.rotation(r, 1), placement.rotation(r, 2)});
  }
  nlohmann::json inputs = {
      {"model", report.request.model_path.string()},
      {"units", report.request.load.units},
      {"fit_mm", report.request.load.fit_mm ? nlohmann::json(*report.request.load.fit_mm) : nlohmann::json()},
      {"up", std::string(1, report.request.load.up)},
      {"scale", placement.scale},
      {"placement",
       {{"rotation", rotation},
        {"offset_mm", {placement.offset_mm.x(), placement.offset_mm.y(), placement.offset_mm.z()}}}},
      {"material", {{"name", report.material.name}, {"hash", report.material.content_hash}}},
      {"machine", {{"name", report.machine.name}, {"hash", report.machine.content_hash}}},
      {"max_triangle_area_mm2", report.request.max_triangle_area_mm2},
      {"bending_stiffness_n_mm", report.request.settings.bending_stiffness_n_mm},
      {"compression",
       report.request.settings.compression == CompressionModel::tension_field ? "tension_field" : "elastic"}};
  nlohmann::json stages = {{"loading", stage_json(report.result.loading, with_timings)},
                           {"vacuum", stage_json(report.result.vacuum, with_timings)}};
  if (with_timings) {
    for (const StageTime& t : report.stage_times) {
      stages[t.name] = {{"seconds", t.seconds}};
    }
  }
  const SimulationResult& r = report.result;
  nlohmann::json j = {{"schema", 1},
                      {"tool", fmt::format("thermoform-sim {}", version())},
                      {"inputs", inputs},
                      {"mold",
                       {{"vertices", report.mold.vertices_mm.rows()},
                        {"faces", report.mold.faces.rows()},
                        {"closed_by_extrusion", report.mold.closing_faces_begin >= 0}}},
                      {"sheet",
                       {{"vertices", report.sheet_vertices},
                        {"triangles", report.sheet_triangles},
                        {"clamped_vertices", report.clamped_vertices},
                        {"min_angle_deg", report.sheet_min_angle_deg},
                        {"max_triangle_area_mm2", report.sheet_max_area_mm2}}},
                      {"stages", stages},
                      {"final_residual_n", r.final_residual_n},
                      {"final_pressure_pa", r.final_pressure_pa},
                      {"attached_fraction", r.attached_fraction},
                      {"max_area_ratio", r.max_area_ratio},
                      {"min_thickness_mm", r.min_thickness_mm},
                      {"converged", r.converged},
                      {"warnings", report.warnings}};
  if (report.pattern_plan) {
    j.update(detail::pattern_plan_summary(report.pattern, with_timings));
  }
  return j.dump(2) + "\n";
}

void write_formed_sheet_ply(const FormedSheet& formed, const fs::path& path)
{
  std::ofstream out(path, std::ios::binary);
  if (!out) {
    throw InputError(path.string() + ": cannot be written");
  }
  const auto nv = formed.positions_mm.rows();
  const auto nf = formed.sheet.triangles.rows();
  out << "ply\nformat ascii 1.0\ncomment thermoform-sim formed sheet, mm, machine frame\n"
      << "element vertex " << nv << "\n"
      << "property double x\nproperty double y\nproperty double z\n"
      << "property double rest_x\nproperty double rest_y\n"
      << "property uchar attached\nproperty int attach_step\n"
      << "element face " << nf << "\n"
      << "property list uchar int vertex_indices\nproperty double area_ratio\nproperty double thickness_mm\n"
      << "end_header\n";
  for (Eigen::Index v = 0; v < nv; ++v) {
    const int step = formed.attached_step[static_cast<std::size_t>(v)];
    out << fmt::format("{:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {} {}\n", formed.positions_mm(v, 0),
                       formed.positions_mm(v, 1), formed.positions_mm(v, 2), formed.sheet.rest_mm(v, 0),
                       formed.sheet.rest_mm(v, 1), step >= 0 ? 1 : 0, step);
  }
  for (Eigen::Index f = 0; f < nf; ++f) {
    out << fmt::format("3 {} {} {} {:.17g} {:.17g}\n", formed.sheet.triangles(f, 0),
                       formed.sheet.triangles(f, 1), formed.sheet.triangles(f, 2), formed.area_ratio[f],
                       formed.thickness_mm[f]);
  }
  out.flush();
  if (!out) {
    throw InputError(path.string() + ": write failed");
  }
}

void write_plan_outputs(PlanReport& report)
{
  const auto started = Clock::now();
  const fs::path dir = report.request.out_dir;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw InputError(dir.string() + ": cannot create the output directory (" + ec.message() + ")");
  }
  std::random_device random;
  const fs::path tmp = dir / fmt::format(".tmp-{:08x}", random());
  fs::create_directory(tmp, ec);
  if (ec) {
    throw InputError(tmp.string() + ": cannot create (" + ec.message() + ")");
  }
  try {
    write_formed_sheet_ply(report.result.formed, tmp / "sheet_formed.ply");
    report.stage_times.push_back({"write", seconds_since(started)});
    detail::write_pattern_stages(report, tmp);
    {
      std::ofstream out(tmp / "summary.json", std::ios::binary);
      out << summary_json(report, true);
      if (!out.flush()) {
        throw InputError((tmp / "summary.json").string() + ": write failed");
      }
    }
    // The summary goes last: its presence means the files next to it are complete.
    std::vector<fs::path> written;
    for (const fs::directory_entry& entry : fs::directory_iterator(tmp)) {
      if (entry.path().filename() != "summary.json") {
        written.push_back(entry.path().filename());
      }
    }
    for (const fs::path& name : written) {
      fs::rename(tmp / name, dir / name);
    }
    if (report.pattern_plan) {
      // An earlier run with more passes left pattern_pass_N.tiff files this run did not replace.
      (void)remove_stale_pass_tiffs(dir.string(), report.pattern.pattern_passes);
    }
    fs::rename(tmp / "summary.json", dir / "summary.json");
    fs::remove(tmp, ec);
  } catch (const fs::filesystem_error& e) {
    fs::remove_all(tmp, ec);
    throw InputError(dir.string() + ": " + e.code().message());
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  report.summary_path = dir / "summary.json";
  report.sheet_path = dir / "sheet_formed.ply";
}

PlanReport run_plan(const PlanRequest& request, const ProgressCallback& progress,
                    const std::atomic<bool>* cancel)
{
  PlanReport report;
  report.request = request;
  auto started = Clock::now();
  load_plan_inputs(report);
  report.stage_times.push_back({"load", seconds_since(started)});
  started = Clock::now();
  SheetMesh sheet = mesh_plan_sheet(report);
  report.stage_times.push_back({"mesh", seconds_since(started)});
  detail::start_pattern_stages(report, sheet);
  simulate_plan(report, std::move(sheet), progress, cancel);
  write_plan_outputs(report);
  return report;
}

}  // namespace thermoform::sim
