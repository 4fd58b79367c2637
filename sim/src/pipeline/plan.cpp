#include "thermoform/sim/plan.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <system_error>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/profile_loader.hpp"
#include "thermoform/sim/version.hpp"

#include "formability/face_rules.hpp"
#include "formability/formability_picture.hpp"
#include "mesh/mold_loader.hpp"
#include "mesh/sheet_mesher.hpp"
#include "output/output_file.hpp"
#include "pattern/pattern_output.hpp"
#include "pattern/texture.hpp"
#include "pipeline/plan_pipeline.hpp"
#include "pipeline/post_forming.hpp"
#include "pockets/user_vents.hpp"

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
                      {"factorization_gflop", 1e-9 * s.factorization_flops},
                      {"max_residual_n", s.max_residual_n},
                      {"converged", s.converged},
                      {"distance_queries", s.distance_queries}};
  if (with_timings) {
    j["seconds"] = s.seconds;
  }
  return j;
}

SimulationSettings simulation_settings(const PlanOptions& options)
{
  SimulationSettings settings;
  settings.bending_stiffness_n_mm = options.bending_stiffness_n_mm;
  settings.membrane = base::from_name<MembraneModel>(options.membrane).value();  // validated: a choice
  settings.residual_stiffness = options.residual_stiffness;
  settings.loading_step_mm = options.loading_step_mm;
  settings.pressure_ramp_steps = options.pressure_ramp_steps;
  settings.max_hold_steps = options.max_hold_steps;
  return settings;
}

PostFormingOptions post_forming_options(const PlanRequest& request, int threads)
{
  const PlanOptions& o = request.options;
  PostFormingOptions post;
  post.vent_threshold_mm3 = o.vent_threshold_mm3;
  post.vents = o.vents;
  if (!o.vents_file.empty()) {
    if (!o.vents) {
      throw InputError("--vents-file and --no-vents: give your vents or none, not both");
    }
    post.user_vents = read_user_vents(o.vents_file);  // before the simulation: a bad file fails fast
  }
  post.texture.texture_path = o.texture;
  post.texture.grid = o.grid_texture;
  if (!o.color.empty()) {
    post.texture.color = parse_color(o.color);
  }
  post.pattern.dpi = o.dpi;
  post.pattern.compensate = o.color_compensation;
  post.pattern.threads = threads;
  post.title = request.model_path.filename().string();
  post.kit = o.kit;
  return post;
}

void record_sheet(PlanReport& report, const SheetMesh& sheet)
{
  const MeshQuality quality = mesh_quality(sheet);
  report.sheet_vertices = static_cast<int>(sheet.rest_mm.rows());
  report.sheet_triangles = static_cast<int>(sheet.triangles.rows());
  report.clamped_vertices = static_cast<int>(std::count(sheet.clamped.begin(), sheet.clamped.end(), 1));
  report.sheet_min_angle_deg = quality.min_angle_deg;
  report.sheet_max_area_mm2 = quality.max_area_mm2;
}

}  // namespace

std::string summary_json(const PlanReport& report, bool with_timings)
{
  const SimulationSettings settings = simulation_settings(report.request.options);
  const Placement& placement = report.mold.placement;
  nlohmann::json rotation = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) {
    rotation.push_back({placement.rotation(r, 0), placement.rotation(r, 1), placement.rotation(r, 2)});
  }
  nlohmann::json inputs = {
      {"model", report.request.model_path.string()},
      {"units", placement.units},  // as read: the user's --units or the format's
      {"fit_mm",
       report.request.options.fit_mm ? nlohmann::json(*report.request.options.fit_mm) : nlohmann::json()},
      {"up", std::string(1, placement.up)},
      {"scale", placement.scale},
      {"placement",
       {{"rotation", rotation},
        {"offset_mm", {placement.offset_mm.x(), placement.offset_mm.y(), placement.offset_mm.z()}}}},
      {"material", {{"name", report.material.name}, {"hash", report.material.content_hash}}},
      {"machine", {{"name", report.machine.name}, {"hash", report.machine.content_hash}}},
      {"max_triangle_area_mm2", report.request.options.max_triangle_area_mm2},
      {"bending_stiffness_n_mm", settings.bending_stiffness_n_mm},
      {"membrane", base::name_of(settings.membrane)},
      {"residual_stiffness", residual_stiffness_of(settings)},
      {"factorization", base::name_of(factorization_of(settings))},
      {"block_kernel", base::name_of(block_kernel_of(settings))}};
  nlohmann::json stages = {{"loading", stage_json(report.result.loading, with_timings)},
                           {"vacuum", stage_json(report.result.vacuum, with_timings)}};
  if (with_timings) {
    for (const StageTime& t : report.stage_times) {
      stages[t.name] = {{"seconds", t.seconds}};
    }
  }
  const FormingStats& r = report.result;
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
  nlohmann::json counts = {{"error", 0}, {"warning", 0}, {"note", 0}};
  for (const FormabilityFinding& f : report.formability) {
    const std::string severity(base::name_of(f.severity));
    counts[severity] = counts[severity].get<int>() + 1;
  }
  j["formability"] = counts;
  if (report.post_forming) {
    j.update(post_forming_summary_json(*report.post_forming, with_timings));
  }
  return j.dump(2) + "\n";
}

namespace {

/// sheet_formed.ply: per vertex the formed position (x, y, z), the rest position (rest_x, rest_y),
/// attached (0/1) and attach_step (-1: never); per face area_ratio and thickness_mm.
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

/// DIR/formability.json alone, for a plan its error findings stop before the simulation.
void write_formability_json(PlanReport& report)
{
  const fs::path dir = report.request.out_dir;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw InputError(dir.string() + ": cannot create the output directory (" + ec.message() + ")");
  }
  report.formability_path = dir / "formability.json";
  try {
    detail::write_text_file(report.formability_path,
                            formability_json(report.mold, report.machine, report.formability));
    write_formability_png(dir / "formability.png", report.mold, report.formability,
                          report.request.model_path.filename().string());
  } catch (const std::runtime_error& e) {
    throw InputError(e.what());
  }
}

/// Below this much free space on the output's filesystem a failed write is reported as the full disk it
/// most likely is: cairo and the mesh writers say only "write error".
constexpr std::uintmax_t low_disk_bytes = std::uintmax_t{1} << 20;

/// `what`, followed by the disk's state when it is (nearly) full. Call before the temporary files go.
std::string with_disk_state(const fs::path& dir, const std::string& what)
{
  std::error_code ec;
  const auto space = fs::space(dir, ec);
  if (ec || space.available >= low_disk_bytes) {
    return what;
  }
  return fmt::format("{} (No space left on device: {} bytes free on the filesystem of {})", what,
                     space.available, dir.string());
}

/// DIR/summary.json, formability.json, sheet_formed.ply and the stages' files, written into a fresh
/// DIR/.tmp-* directory and renamed into place so DIR never holds half a result. Throws InputError when DIR
/// cannot be created or written.
void write_plan_outputs(PlanReport& report, PlanPipeline& pipeline, const SimulationResult& result)
{
  const auto started = Clock::now();
  const fs::path dir = report.request.out_dir;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw InputError(dir.string() + ": cannot create the output directory (" + ec.message() + ")");
  }
  // A run killed while writing (kill -9, power cut) left its temporary directory behind.
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    if (entry.path().filename().string().starts_with(".tmp-")) {
      std::error_code ignored;
      fs::remove_all(entry.path(), ignored);
    }
  }
  std::random_device random;
  const fs::path tmp = dir / fmt::format(".tmp-{:08x}", random());
  fs::create_directory(tmp, ec);
  if (ec) {
    throw InputError(tmp.string() + ": cannot create (" + ec.message() + ")");
  }
  try {
    write_formed_sheet_ply(result.formed, tmp / "sheet_formed.ply");
    report.stage_times.push_back({"write", seconds_since(started)});
    PostFormingResult post = pipeline.write_post_forming(tmp, result);
    report.warnings.insert(report.warnings.end(), post.warnings.begin(), post.warnings.end());
    report.formability.insert(report.formability.end(), post.findings.begin(), post.findings.end());
    formability::sort_findings(report.formability);
    detail::write_text_file(tmp / "formability.json",
                            formability_json(report.mold, report.machine, report.formability));
    write_formability_png(tmp / "formability.png", report.mold, report.formability,
                          report.request.model_path.filename().string());
    report.post_forming = std::move(post);  // the summary; the forest and vents end with their files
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
      if (fs::is_directory(tmp / name)) {
        fs::remove_all(dir / name);  // a directory is not renamed over a non-empty one (DIR/kit/)
      }
      fs::rename(tmp / name, dir / name);
    }
    if (report.post_forming && !(report.post_forming->kit && report.post_forming->kit->written)) {
      fs::remove_all(dir / "kit");  // an earlier run's kit does not belong to this plan
    }
    if (report.post_forming) {
      // An earlier run with more passes left pattern_pass_N.tiff files this run did not replace.
      (void)remove_stale_pass_tiffs(dir.string(), report.post_forming->pattern_passes);
    }
    fs::rename(tmp / "summary.json", dir / "summary.json");
    fs::remove(tmp, ec);
  } catch (const fs::filesystem_error& e) {
    fs::remove_all(tmp, ec);
    throw InputError(dir.string() + ": " + e.code().message());
  } catch (const std::runtime_error& e) {
    const std::string why = with_disk_state(dir, e.what());
    fs::remove_all(tmp, ec);
    if (why != e.what()) {
      throw InputError(why);
    }
    throw;
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  report.summary_path = dir / "summary.json";
  report.formability_path = dir / "formability.json";
  report.sheet_path = dir / "sheet_formed.ply";
}

}  // namespace

PlanReport run_plan(const PlanRequest& request, const ProgressCallback& progress,
                    const std::atomic<bool>* cancel)
{
  validate_plan_options(request.options, PlanOptionNaming::command_line);
  PlanReport report;
  report.request = request;
  auto started = Clock::now();
  const fs::path config = request.config_dir.empty() ? default_config_dir() : request.config_dir;
  report.material = resolve_material(request.options.material, config);
  report.machine = resolve_machine(request.options.machine, config);
  MoldLoadOptions load = mold_load_options(request.options);
  load.check_machine_fit = false;  // the formability checks report the fit, with the same message
  report.mold = load_mold(request.model_path, load, report.machine);
  report.warnings.insert(report.warnings.end(), report.mold.notes.begin(), report.mold.notes.end());
  report.formability = check_formability(report.mold, report.machine);
  if (const FormabilityFinding* worst = first_error(report.formability)) {
    write_formability_json(report);
    throw FormabilityError(worst->message);
  }
  report.stage_times.push_back({"load", seconds_since(started)});

  started = Clock::now();
  auto setup = make_forming_setup(report.mold, report.machine, request.options.max_triangle_area_mm2);
  record_sheet(report, setup->sheet);
  report.stage_times.push_back({"mesh", seconds_since(started)});

  const SimulationSettings settings = simulation_settings(request.options);
  PlanPipeline pipeline(std::move(setup), report.material, settings,
                        post_forming_options(request, settings.threads));
  pipeline.set_progress(progress);
  pipeline.set_cancel(cancel);
  const SimulationResult result = pipeline.simulate();
  report.result = result;
  report.warnings.insert(report.warnings.end(), result.warnings.begin(), result.warnings.end());
  write_plan_outputs(report, pipeline, result);
  return report;
}

}  // namespace thermoform::sim
