// thermoform-sim calibrate / calibration-mold (docs/calibration.md).
#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "thermoform/sim/calibration.hpp"
#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "commands.hpp"

namespace thermoform::sim::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using sim::InputError;

std::atomic<bool> g_interrupted{false};

extern "C" void on_interrupt(int /*signal*/)
{
  g_interrupted = true;
}

// "MIN:MAX" or "MIN:MAX:N".
sim::ParameterAxis parse_axis(const std::string& name, const std::string& text, int default_count, bool log)
{
  sim::ParameterAxis axis;
  axis.name = name;
  axis.count = default_count;
  axis.log_spacing = log;
  double min = 0;
  double max = 0;
  int count = 0;
  char tail = 0;
  const int n = std::sscanf(text.c_str(), "%lf:%lf:%d%c", &min, &max, &count, &tail);
  if (n == 2 || n == 3) {
    axis.min = min;
    axis.max = max;
    if (n == 3) {
      axis.count = count;
    }
  } else {
    throw InputError(fmt::format("--{} {}: expected MIN:MAX or MIN:MAX:COUNT",
                                 name == "sigma0" ? "sigma0" : "hardening", text));
  }
  axis.validate();
  return axis;
}

void write_json_atomically(const fs::path& file, const json& doc)
{
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) {
      throw InputError(fmt::format("{}: cannot write", file.string()));
    }
    out << doc.dump(2) << '\n';
    if (!out) {
      throw InputError(fmt::format("{}: write failed", file.string()));
    }
  }
  fs::rename(tmp, file);
}

json run_json(const sim::CalibrationRun& r)
{
  json j = {{"round", r.round},
            {"i", r.i},
            {"j", r.j},
            {"sigma0_pa", r.sigma0_pa},
            {"K_pa", r.hardening_pa},
            {"ok", r.ok},
            {"seconds", r.seconds}};
  if (r.ok) {
    j["rms_mm"] = r.rms_mm;
  }
  if (!r.failure.empty()) {
    j["note"] = r.failure;
  }
  return j;
}

// JSON has no NaN or infinity.
json finite_or_null(double value)
{
  return std::isfinite(value) ? json(value) : json(nullptr);
}

json axis_json(const sim::ParameterAxis& a)
{
  return {{"min", a.min}, {"max", a.max}, {"count", a.count}, {"spacing", a.log_spacing ? "log" : "linear"}};
}

json material_json(const sim::MaterialProfile& m)
{
  return {{"schema", sim::profile_schema_version},
          {"name", m.name},
          {"youngs_modulus_pa", m.youngs_modulus_pa},
          {"poisson_ratio", m.poisson_ratio},
          {"yield_stress_pa", m.yield_stress_pa},
          {"hardening_pa", m.hardening_pa},
          {"thickness_mm", m.thickness_mm},
          {"repulsion_n_per_m3", m.repulsion_n_per_m3},
          {"friction", m.friction},
          {"surface", base::name_of(m.surface)},
          {"heat_seconds", m.heat_seconds},
          {"transfer_limit_seconds", m.transfer_limit_seconds},
          {"vacuum_hold_seconds", m.vacuum_hold_seconds}};
}

std::string format_duration(double seconds)
{
  const int s = static_cast<int>(seconds + 0.5);
  return s >= 60 ? fmt::format("{}m{:02d}s", s / 60, s % 60) : fmt::format("{}s", s);
}

struct CalibrateOptions {
  fs::path measurements;
  std::string material = "pe-1mm";
  std::string machine = "paper-former";
  fs::path out;
  std::string sigma0 = "100:600";
  std::string hardening = "500:3000";
  int count = 20;
  bool log = false;
  bool refine = false;
  int refine_count = 0;
  bool resume = false;
  int threads = 0;
  double max_triangle_area_mm2 = 8.0;
};

int run_calibrate(const CalibrateOptions& o)
{
  const fs::path config = sim::default_config_dir();
  const sim::MaterialProfile base = sim::resolve_material(o.material, config);
  const sim::MachineProfile machine = sim::resolve_machine(o.machine, config);
  sim::CalibrationGrid grid;
  grid.sigma0 = parse_axis("sigma0", o.sigma0, o.count, o.log);
  grid.hardening = parse_axis("K", o.hardening, o.count, o.log);
  if (!(o.max_triangle_area_mm2 > 0)) {
    throw InputError(fmt::format("--max-triangle-area {}: must be positive", o.max_triangle_area_mm2));
  }
  const sim::Measurements measurements =
      sim::load_measurements(o.measurements, machine.working_area_x_mm / 2, machine.working_area_y_mm / 2);
  if (measurements.points.size() < 2) {
    throw InputError(fmt::format("{}: {} measured point(s) cannot determine 2 parameters (sigma0, K)",
                                 measurements.source, measurements.points.size()));
  }

  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) {
    throw InputError(fmt::format("{}: cannot create the output directory: {}", o.out.string(), ec.message()));
  }
  const std::string settings_key = sim::fnv1a64_hex(json{
      {"sigma0", axis_json(grid.sigma0)},
      {"K", axis_json(grid.hardening)},
      {"refine", o.refine},
      {"refine_count", o.refine_count},
      {"measurements", measurements.content_hash},
      {"material", base.content_hash},
      {"machine", machine.content_hash},
      {"max_triangle_area_mm2",
       o.max_triangle_area_mm2}}.dump());
  sim::CalibrationJournal journal(o.out / "runs.jsonl", settings_key, o.resume);
  if (o.resume && !journal.recorded().empty()) {
    fmt::print(stderr, "resuming: {} run(s) already done\n", journal.recorded().size());
  }

  const sim::PointSimulator simulate =
      sim::make_cone_point_simulator(measurements, base, machine, o.max_triangle_area_mm2);

  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  int last_decile = -1;
  sim::CalibrationOptions options;
  options.threads = o.threads;
  options.refine = o.refine;
  options.refine_count = o.refine_count;
  options.cancel = &g_interrupted;
  options.on_progress = [&](const sim::CalibrationProgress& p) {
    const std::string best = p.best ? fmt::format("best sigma0 {:.0f} K {:.0f} rms {:.3f} mm",
                                                  p.best->sigma0_pa, p.best->hardening_pa, p.best->rms_mm)
                                    : std::string("no fit yet");
    constexpr int width = 30;
    const int filled = p.total > 0 ? p.done * width / p.total : width;
    const std::string bar = std::string(static_cast<std::size_t>(filled), '#') +
                            std::string(static_cast<std::size_t>(width - filled), '-');
    const std::string line = fmt::format("round {} [{}] {}/{}  {}  {} left", p.round + 1, bar, p.done,
                                         p.total, best, format_duration(p.eta_seconds));
    if (tty) {
      fmt::print(stderr, "\r{}\033[K", line);
    } else if (const int decile = p.total > 0 ? p.done * 10 / p.total : 10; decile != last_decile) {
      last_decile = decile;
      fmt::print(stderr, "{}\n", line);
    }
  };
  const sim::CalibrationResult result = sim::run_calibration(grid, measurements, simulate, options, &journal);
  if (tty) {
    fmt::print(stderr, "\n");
  }
  if (result.cancelled) {
    fmt::print(stderr, "calibration interrupted: {} run(s) kept in {}; run again with --resume\n",
               result.runs.size(), (o.out / "runs.jsonl").string());
    return 130;
  }
  if (!result.best) {
    fmt::print(stderr, "calibration: no simulation succeeded; see {}\n", (o.out / "runs.jsonl").string());
    return 1;
  }

  json runs = json::array();
  for (const auto& r : result.runs) {
    runs.push_back(run_json(r));
  }
  json neighbours = json::array();
  for (const auto& r : result.neighbours) {
    neighbours.push_back(run_json(r));
  }
  json calibration = {{"measurements", measurements.source},
                      {"measurement_hash", measurements.content_hash},
                      {"base_material", base.name},
                      {"base_material_hash", base.content_hash},
                      {"machine", machine.name},
                      {"machine_hash", machine.content_hash},
                      {"max_triangle_area_mm2", o.max_triangle_area_mm2},
                      {"grid", {{"sigma0", axis_json(grid.sigma0)}, {"K", axis_json(grid.hardening)}}},
                      {"best", run_json(*result.best)},
                      {"neighbours", neighbours},
                      {"determined", result.determined},
                      {"minimum_contrast", finite_or_null(result.minimum_contrast)},
                      {"grid_spread", finite_or_null(result.grid_spread)},
                      {"runs", runs}};
  if (result.refined_grid) {
    calibration["refined_grid"] = {{"sigma0", axis_json(result.refined_grid->sigma0)},
                                   {"K", axis_json(result.refined_grid->hardening)}};
  }
  write_json_atomically(o.out / "calibration.json", calibration);
  sim::write_error_map_png(result, o.out / "error_map.png");

  sim::MaterialProfile fitted = base;
  fitted.name = base.name + "-calibrated";
  fitted.yield_stress_pa = result.best->sigma0_pa;
  fitted.hardening_pa = result.best->hardening_pa;
  json profile = material_json(fitted);
  profile["calibrated_from"] = {{"measurements", measurements.source},
                                {"measurement_hash", measurements.content_hash},
                                {"base_material_hash", base.content_hash},
                                {"rms_mm", result.best->rms_mm},
                                {"determined", result.determined}};
  const fs::path profile_path = o.out / (fitted.name + ".json");
  write_json_atomically(profile_path, profile);
  // Read it back: the profile we hand the user must load like any other.
  (void)sim::load_material_profile(profile_path);

  fmt::print("{}\n", sim::calibration_summary_line(result));
  if (!result.determined) {
    fmt::print(
        stderr,
        "warning: the error map has no sharp minimum; the written values fit no better than their "
        "neighbours, and simulations with any of them predict the same sheet within the errors above\n");
  }
  fmt::print("wrote {}, {}, {}\n", profile_path.string(), (o.out / "calibration.json").string(),
             (o.out / "error_map.png").string());
  return 0;
}

}  // namespace

void add_calibrate_command(CLI::App& app, int& exit_code)
{
  auto options = std::make_shared<CalibrateOptions>();
  CLI::App* cmd = app.add_subcommand("calibrate", "fit sigma0 and K from a forming over the truncated cone");
  cmd->add_option("measurements", options->measurements, "measurement file (docs/calibration.md)")
      ->required();
  cmd->add_option("--material", options->material, "base material profile (name or path)");
  cmd->add_option("--machine", options->machine, "machine profile (name or path)");
  cmd->add_option("--out", options->out, "output directory")->required();
  cmd->add_option("--sigma0", options->sigma0, "sigma0 range in Pa, MIN:MAX[:COUNT]");
  cmd->add_option("--hardening", options->hardening, "K range in Pa, MIN:MAX[:COUNT]");
  cmd->add_option("--count", options->count, "values per axis when a range has no COUNT");
  cmd->add_flag("--log", options->log, "log spacing instead of linear");
  cmd->add_flag("--refine", options->refine, "a second round around the best cell");
  cmd->add_option("--refine-count", options->refine_count, "values per axis in the refinement round");
  cmd->add_flag("--resume", options->resume, "keep the runs already in OUT/runs.jsonl");
  cmd->add_option("--threads", options->threads, "parallel simulations (0: all cores)");
  cmd->add_option("--max-triangle-area", options->max_triangle_area_mm2, "sheet mesh bound in mm^2");
  cmd->callback([options, &exit_code] {
    try {
      exit_code = run_calibrate(*options);
    } catch (const InputError& e) {
      fmt::print(stderr, "{}\n", e.what());
      exit_code = 2;
    }
  });
}

void add_calibration_mold_command(CLI::App& app, int& exit_code)
{
  struct Options {
    fs::path out;
    double height_mm = 30;
    double top_radius_mm = 10;
    double bottom_radius_mm = 20;
    int segments = 256;
  };
  auto options = std::make_shared<Options>();
  CLI::App* cmd =
      app.add_subcommand("calibration-mold", "write the printable truncated cone of Sec. 7.1 (STL, mm)");
  cmd->add_option("--out", options->out, "STL file to write")->required();
  cmd->add_option("--height", options->height_mm, "cone height in mm");
  cmd->add_option("--top-radius", options->top_radius_mm, "top radius in mm");
  cmd->add_option("--bottom-radius", options->bottom_radius_mm, "bottom radius in mm");
  cmd->add_option("--segments", options->segments, "facets around");
  cmd->callback([options, &exit_code] {
    try {
      if (!(options->height_mm > 0) || !(options->top_radius_mm > 0) ||
          !(options->bottom_radius_mm >= options->top_radius_mm) || options->segments < 8) {
        throw InputError("calibration-mold: need height > 0, 0 < top radius <= bottom radius, segments >= 8");
      }
      const sim::MachineProfile machine = sim::resolve_machine("paper-former", sim::default_config_dir());
      sim::write_calibration_mold(options->out, machine, options->height_mm, options->top_radius_mm,
                                  options->bottom_radius_mm, options->segments);
      fmt::print("wrote {} (truncated cone {:g} mm high, radii {:g} / {:g} mm)\n", options->out.string(),
                 options->height_mm, options->top_radius_mm, options->bottom_radius_mm);
      exit_code = 0;
    } catch (const InputError& e) {
      fmt::print(stderr, "{}\n", e.what());
      exit_code = 2;
    }
  });
}

}  // namespace thermoform::sim::cli
