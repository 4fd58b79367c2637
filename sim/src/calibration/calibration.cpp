#include "thermoform/sim/calibration.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "thermoform/base/strict_json.hpp"
#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/profile_loader.hpp"

namespace thermoform::sim {
namespace {

using nlohmann::json;

/// `key` of `r` as exactly `size` numbers.
Eigen::VectorXd number_array(base::ObjectReader& r, std::string_view key, int size)
{
  const json& value = r.value(key);
  if (!value.is_array() || static_cast<int>(value.size()) != size) {
    r.fail(key, fmt::format("expected an array of {} numbers", size));
  }
  Eigen::VectorXd out(size);
  for (int k = 0; k < size; ++k) {
    if (!value[k].is_number()) {
      r.fail(fmt::format("{}[{}]", key, k), fmt::format("expected a number, got {}", value[k].type_name()));
    }
    out[k] = value[k].get<double>();
  }
  return out;
}

json run_to_json(const CalibrationRun& run)
{
  json j = {{"round", run.round},
            {"i", run.i},
            {"j", run.j},
            {"sigma0_pa", run.sigma0_pa},
            {"K_pa", run.hardening_pa},
            {"ok", run.ok},
            {"seconds", run.seconds}};
  if (run.ok) {
    j["rms_mm"] = run.rms_mm;
  } else {
    j["failure"] = run.failure;
  }
  return j;
}

CalibrationRun run_from_json(const json& j)
{
  CalibrationRun run;
  run.round = j.at("round").get<int>();
  run.i = j.at("i").get<int>();
  run.j = j.at("j").get<int>();
  run.sigma0_pa = j.at("sigma0_pa").get<double>();
  run.hardening_pa = j.at("K_pa").get<double>();
  run.ok = j.at("ok").get<bool>();
  run.seconds = j.value("seconds", 0.0);
  if (run.ok) {
    run.rms_mm = j.at("rms_mm").get<double>();
  } else {
    run.failure = j.value("failure", std::string{});
  }
  return run;
}

bool better(const CalibrationRun& a, const std::optional<CalibrationRun>& b)
{
  if (!a.ok) {
    return false;
  }
  if (!b) {
    return true;
  }
  // Ties broken by grid position so the answer does not depend on thread timing.
  if (a.rms_mm != b->rms_mm) {
    return a.rms_mm < b->rms_mm;
  }
  return std::tie(a.round, a.i, a.j) < std::tie(b->round, b->i, b->j);
}

}  // namespace

Measurements load_measurements(const std::filesystem::path& file, double working_half_extent_x_mm,
                               double working_half_extent_y_mm)
{
  try {
    const std::string name = file.string();
    const json doc = base::read_json_file(file);
    base::ObjectReader r(doc, name);
    if (r.integer("schema") != 1) {
      r.fail("schema", "expected 1");
    }
    (void)r.optional_value("comment");  // free text for the user

    Measurements m;
    m.source = name;
    m.content_hash = fnv1a64_hex(doc.dump());

    if (auto cone = r.optional_object("cone")) {
      m.cone.height_mm = cone->number_or("height_mm", 30.0);
      m.cone.top_radius_mm = cone->number_or("top_radius_mm", 10.0);
      m.cone.bottom_radius_mm = cone->number_or("bottom_radius_mm", 20.0);
      cone->finish();
      if (m.cone.height_mm <= 0 || m.cone.top_radius_mm <= 0 ||
          m.cone.bottom_radius_mm < m.cone.top_radius_mm) {
        r.fail("cone", "need height > 0 and 0 < top radius <= bottom radius");
      }
    }

    std::optional<double> pitch_mm;
    Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero();
    if (auto grid = r.optional_object("grid")) {
      pitch_mm = grid->number("pitch_mm");
      if (*pitch_mm <= 0) {
        grid->fail("pitch_mm", "must be positive");
      }
      if (grid->contains("origin_mm")) {
        origin_mm = number_array(*grid, "origin_mm", 2);
      }
      grid->finish();
    }

    const json& points = r.value("points");
    if (!points.is_array()) {
      r.fail("points", fmt::format("expected an array, got {}", points.type_name()));
    }
    r.finish();
    for (std::size_t index = 0; index < points.size(); ++index) {
      base::ObjectReader p(points[index], name, fmt::format("points[{}]", index));
      MeasuredPoint point;
      if (p.contains("sheet_mm") == p.contains("grid")) {
        p.fail("give exactly one of sheet_mm and grid");
      }
      if (p.contains("sheet_mm")) {
        point.sheet_mm = number_array(p, "sheet_mm", 2);
      } else {
        if (!pitch_mm) {
          p.fail("grid", "grid indices need the top-level grid.pitch_mm");
        }
        const Eigen::Vector2d ij = number_array(p, "grid", 2);
        point.sheet_mm = origin_mm + *pitch_mm * ij;
      }
      if (std::abs(point.sheet_mm.x()) > working_half_extent_x_mm ||
          std::abs(point.sheet_mm.y()) > working_half_extent_y_mm) {
        p.fail(fmt::format("sheet position ({:.2f}, {:.2f}) mm is off the clamped sheet area",
                           point.sheet_mm.x(), point.sheet_mm.y()));
      }
      if (p.contains("formed_mm") == p.contains("height_mm")) {
        p.fail("give exactly one of formed_mm and height_mm");
      }
      if (p.contains("formed_mm")) {
        point.formed_mm = number_array(p, "formed_mm", 3);
      } else {
        point.height_mm = p.number("height_mm");
        if (*point.height_mm < 0) {
          p.fail("height_mm", "a height above the bed cannot be negative");
        }
      }
      (void)p.optional_value("label");
      p.finish();
      m.points.push_back(point);
    }
    return m;
  } catch (const base::JsonError& e) {
    throw InputError(e.what());
  }
}

void ParameterAxis::validate() const
{
  if (!std::isfinite(min) || !std::isfinite(max) || min <= 0 || max <= 0) {
    throw InputError(
        fmt::format("{} range: {} .. {}: both ends must be positive and finite", name, min, max));
  }
  if (min > max) {
    throw InputError(fmt::format("{} range: {} .. {}: empty (min > max)", name, min, max));
  }
  if (count < 1) {
    throw InputError(fmt::format("{} range: count {}: need at least one value", name, count));
  }
  if (count > 1 && min == max) {
    throw InputError(fmt::format("{} range: {} .. {}: empty range for {} values", name, min, max, count));
  }
}

std::vector<double> ParameterAxis::values() const
{
  validate();
  std::vector<double> out(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    const double t = count == 1 ? 0.0 : static_cast<double>(k) / (count - 1);
    out[static_cast<std::size_t>(k)] =
        log_spacing ? std::exp(std::log(min) + t * (std::log(max) - std::log(min))) : min + t * (max - min);
  }
  return out;
}

double rms_error_mm(const Measurements& measurements, const std::vector<Eigen::Vector3d>& simulated)
{
  if (simulated.size() != measurements.points.size() || simulated.empty()) {
    return std::numeric_limits<double>::infinity();
  }
  double sum = 0.0;
  for (std::size_t k = 0; k < simulated.size(); ++k) {
    const MeasuredPoint& p = measurements.points[k];
    if (p.formed_mm) {
      sum += (simulated[k] - *p.formed_mm).squaredNorm();
    } else {
      const double dz = simulated[k].z() - *p.height_mm;
      sum += dz * dz;
    }
  }
  return std::sqrt(sum / static_cast<double>(simulated.size()));
}

struct CalibrationJournal::Impl {
  std::mutex mutex;
  int fd = -1;
};

CalibrationJournal::CalibrationJournal(std::filesystem::path path, std::string settings_key, bool resume)
    : path_(std::move(path)), impl_(std::make_unique<Impl>())
{
  bool have_header = false;
  if (resume && std::filesystem::exists(path_)) {
    std::ifstream in(path_);
    std::string line;
    while (std::getline(in, line)) {
      json j;
      try {
        j = json::parse(line);
      } catch (const json::parse_error&) {
        break;  // a torn last line from an interrupted write
      }
      if (!have_header) {
        if (!j.is_object() || j.value("settings", std::string{}) != settings_key) {
          throw InputError(
              fmt::format("{}: was written for other calibration settings (grid, measurements or "
                          "base profile changed); run without --resume to start over",
                          path_.string()));
        }
        have_header = true;
        continue;
      }
      try {
        recorded_.push_back(run_from_json(j));
      } catch (const json::exception&) {
        break;
      }
    }
  }
  // Rewrite the file with only the intact records so a torn line never sits mid-file.
  const std::filesystem::path tmp = path_.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) {
      throw InputError(fmt::format("{}: cannot write the calibration journal", tmp.string()));
    }
    out << json{{"settings", settings_key}}.dump() << '\n';
    for (const CalibrationRun& run : recorded_) {
      out << run_to_json(run).dump() << '\n';
    }
  }
  std::filesystem::rename(tmp, path_);
  impl_->fd = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (impl_->fd < 0) {
    throw InputError(fmt::format("{}: cannot append to the calibration journal", path_.string()));
  }
}

CalibrationJournal::~CalibrationJournal()
{
  if (impl_ && impl_->fd >= 0) {
    ::close(impl_->fd);
  }
}

void CalibrationJournal::record(const CalibrationRun& run)
{
  const std::string line = run_to_json(run).dump() + "\n";
  std::lock_guard lock(impl_->mutex);
  // One write() per record: an interruption leaves at most one torn last line.
  const ssize_t written = ::write(impl_->fd, line.data(), line.size());
  if (written != static_cast<ssize_t>(line.size())) {
    throw std::runtime_error(fmt::format("{}: short write to the calibration journal", path_.string()));
  }
  ::fdatasync(impl_->fd);
}

CalibrationGrid refinement_grid(const CalibrationGrid& grid, int best_i, int best_j, int count)
{
  auto around = [count](const ParameterAxis& axis, int best) {
    const std::vector<double> v = axis.values();
    ParameterAxis out = axis;
    const int last = static_cast<int>(v.size()) - 1;
    out.min = v[static_cast<std::size_t>(std::max(0, best - 1))];
    out.max = v[static_cast<std::size_t>(std::min(last, best + 1))];
    out.count = out.min == out.max ? 1 : count;
    return out;
  };
  return CalibrationGrid{around(grid.sigma0, best_i), around(grid.hardening, best_j)};
}

namespace {

// One round of the grid search; runs already in `done` are not redone.
void run_round(int round, const CalibrationGrid& grid, const Measurements& measurements,
               const PointSimulator& simulate, const CalibrationOptions& options, CalibrationJournal* journal,
               std::vector<CalibrationRun>& all_runs, std::optional<CalibrationRun>& best, bool& cancelled)
{
  const std::vector<double> s_values = grid.sigma0.values();
  const std::vector<double> k_values = grid.hardening.values();
  const int ns = static_cast<int>(s_values.size());
  const int nk = static_cast<int>(k_values.size());
  const int total = ns * nk;

  std::vector<std::optional<CalibrationRun>> cells(static_cast<std::size_t>(total));
  for (const CalibrationRun& run : all_runs) {
    if (run.round == round && run.i >= 0 && run.i < ns && run.j >= 0 && run.j < nk) {
      cells[static_cast<std::size_t>(run.i * nk + run.j)] = run;
    }
  }
  std::vector<int> pending;
  for (int c = 0; c < total; ++c) {
    if (!cells[static_cast<std::size_t>(c)]) {
      pending.push_back(c);
    } else if (better(*cells[static_cast<std::size_t>(c)], best)) {
      best = cells[static_cast<std::size_t>(c)];
    }
  }

  std::mutex mutex;
  std::atomic<std::size_t> next{0};
  int done = total - static_cast<int>(pending.size());
  double busy_seconds = 0.0;
  int fresh = 0;
  const auto started = std::chrono::steady_clock::now();
  const unsigned hw = std::max(1U, std::thread::hardware_concurrency());
  const int threads = std::max(1, std::min<int>(options.threads > 0 ? options.threads : static_cast<int>(hw),
                                                static_cast<int>(std::max<std::size_t>(1, pending.size()))));

  auto report = [&] {
    if (!options.on_progress) {
      return;
    }
    CalibrationProgress p;
    p.done = done;
    p.total = total;
    p.round = round;
    p.best = best;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    p.eta_seconds = fresh > 0 ? elapsed / fresh * (total - done) : 0.0;
    options.on_progress(p);
  };
  report();

  auto worker = [&] {
    for (;;) {
      if (options.cancel && options.cancel->load()) {
        return;
      }
      const std::size_t k = next.fetch_add(1);
      if (k >= pending.size()) {
        return;
      }
      const int c = pending[k];
      CalibrationRun run;
      run.round = round;
      run.i = c / nk;
      run.j = c % nk;
      run.sigma0_pa = s_values[static_cast<std::size_t>(run.i)];
      run.hardening_pa = k_values[static_cast<std::size_t>(run.j)];
      const auto t0 = std::chrono::steady_clock::now();
      SimulatedPoints sim;
      try {
        sim = simulate(run.sigma0_pa, run.hardening_pa);
      } catch (const std::exception& e) {
        sim.ok = false;
        sim.failure = e.what();
      }
      run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      run.ok = sim.ok;
      if (sim.ok) {
        run.rms_mm = rms_error_mm(measurements, sim.formed_mm);
        run.ok = std::isfinite(run.rms_mm);
        if (!run.ok) {
          run.failure = "simulated point count does not match the measurements";
        }
      } else {
        run.failure = sim.failure;
      }
      if (journal) {
        journal->record(run);
      }
      std::lock_guard lock(mutex);
      cells[static_cast<std::size_t>(c)] = run;
      ++done;
      ++fresh;
      busy_seconds += run.seconds;
      if (better(run, best)) {
        best = run;
      }
      report();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) {
    pool.emplace_back(worker);
  }
  worker();
  for (std::thread& t : pool) {
    t.join();
  }

  std::erase_if(all_runs, [round](const CalibrationRun& r) { return r.round == round; });
  for (const auto& cell : cells) {
    if (cell) {
      all_runs.push_back(*cell);
    } else {
      cancelled = true;
    }
  }
}

}  // namespace

CalibrationResult run_calibration(const CalibrationGrid& grid, const Measurements& measurements,
                                  const PointSimulator& simulate, const CalibrationOptions& options,
                                  CalibrationJournal* journal)
{
  grid.sigma0.validate();
  grid.hardening.validate();
  constexpr std::size_t fitted_parameters = 2;
  if (measurements.points.size() < fitted_parameters) {
    throw InputError(fmt::format("{}: {} measured point(s) cannot determine {} parameters (sigma0, K)",
                                 measurements.source, measurements.points.size(), fitted_parameters));
  }
  if (options.refine && options.refine_count < 0) {
    throw InputError(fmt::format("refine count {}: must not be negative", options.refine_count));
  }

  CalibrationResult result;
  result.grid = grid;
  if (journal) {
    result.runs = journal->recorded();
  }
  std::optional<CalibrationRun> best;
  run_round(0, grid, measurements, simulate, options, journal, result.runs, best, result.cancelled);

  const CalibrationGrid* best_grid = &result.grid;
  if (options.refine && !result.cancelled && best) {
    const int count = options.refine_count > 0 ? options.refine_count : std::max(grid.sigma0.count, 3);
    result.refined_grid = refinement_grid(grid, best->i, best->j, count);
    run_round(1, *result.refined_grid, measurements, simulate, options, journal, result.runs, best,
              result.cancelled);
    if (best && best->round == 1) {
      best_grid = &*result.refined_grid;
    }
  }
  std::sort(result.runs.begin(), result.runs.end(), [](const CalibrationRun& a, const CalibrationRun& b) {
    return std::tie(a.round, a.i, a.j) < std::tie(b.round, b.i, b.j);
  });
  result.best = best;

  if (best) {
    const int ns = best_grid->sigma0.count;
    const int nk = best_grid->hardening.count;
    for (const CalibrationRun& run : result.runs) {
      if (run.round == best->round && !(run.i == best->i && run.j == best->j) &&
          std::abs(run.i - best->i) <= 1 && std::abs(run.j - best->j) <= 1 && run.i < ns && run.j < nk) {
        result.neighbours.push_back(run);
      }
    }
    double lowest_neighbour = std::numeric_limits<double>::infinity();
    for (const CalibrationRun& n : result.neighbours) {
      if (n.ok) {
        lowest_neighbour = std::min(lowest_neighbour, n.rms_mm);
      }
    }
    if (std::isfinite(lowest_neighbour) && best->rms_mm > 0.0) {
      result.minimum_contrast = lowest_neighbour / best->rms_mm - 1.0;
    } else if (std::isfinite(lowest_neighbour)) {
      result.minimum_contrast = lowest_neighbour > 0.0 ? std::numeric_limits<double>::infinity() : 0.0;
    }
    // NaN (no neighbour succeeded) compares false: not determined.
    result.determined = result.minimum_contrast >= kDeterminedContrast;
    double lowest = std::numeric_limits<double>::infinity();
    double highest = 0.0;
    for (const CalibrationRun& run : result.runs) {
      if (run.round == 0 && run.ok) {
        lowest = std::min(lowest, run.rms_mm);
        highest = std::max(highest, run.rms_mm);
      }
    }
    if (std::isfinite(lowest) && lowest > 0.0) {
      result.grid_spread = highest / lowest;
    }
  }
  return result;
}

std::string calibration_summary_line(const CalibrationResult& result)
{
  if (!result.best) {
    return result.cancelled ? "calibration interrupted before any run finished"
                            : "calibration: no run succeeded";
  }
  const CalibrationRun& b = *result.best;
  std::string line = fmt::format("best sigma0 = {:.1f} Pa, K = {:.1f} Pa, RMS error {:.3f} mm", b.sigma0_pa,
                                 b.hardening_pa, b.rms_mm);
  double lowest_neighbour = std::numeric_limits<double>::infinity();
  for (const CalibrationRun& n : result.neighbours) {
    if (n.ok) {
      lowest_neighbour = std::min(lowest_neighbour, n.rms_mm);
    }
  }
  if (std::isfinite(lowest_neighbour)) {
    line += fmt::format("; neighbouring cells {:.3f} mm or more (x{:.2f})", lowest_neighbour,
                        b.rms_mm > 0 ? lowest_neighbour / b.rms_mm : std::numeric_limits<double>::infinity());
  }
  if (!result.determined && !result.cancelled) {
    line += fmt::format(
        "; NOT DETERMINED: the neighbours fit within {:.0f} % of the best, so this forming does not pin "
        "sigma0 and K down (docs/calibration.md)",
        100.0 * kDeterminedContrast);
  }
  if (result.cancelled) {
    line += "; interrupted: resume with --resume";
  }
  return line;
}

}  // namespace thermoform::sim
