#include "thermoform/sim/bench.hpp"

#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <system_error>
#include <unsupported/Eigen/SparseExtra>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "mesh/mold_shapes.hpp"
#include "mesh/sheet_mesher.hpp"
#include "output/output_file.hpp"
#include "parallel/core_round_trip.hpp"
#include "pattern/pattern.hpp"
#include "pipeline/markdown_table.hpp"
#include "pipeline/plan_pipeline.hpp"
#include "solver/factorization_timing.hpp"

namespace thermoform::sim {

namespace {

using Clock = std::chrono::steady_clock;

long peak_rss_mb()
{
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024;  // Linux reports kilobytes
}

// Writes the listed Newton systems of one forming (BenchOptions::write_systems).
class SystemWriter : public SystemObserver {
 public:
  SystemWriter(const BenchOptions& bench, int triangles, std::vector<std::filesystem::path>& written)
      : bench_(bench), triangles_(triangles), written_(written)
  {
  }

  [[nodiscard]] int systems_solved() const { return number_; }

  void on_system(const Eigen::SparseMatrix<double>& lower, const Eigen::VectorXd& rhs) override
  {
    ++number_;
    if (std::find(bench_.write_systems.begin(), bench_.write_systems.end(), number_) ==
        bench_.write_systems.end()) {
      return;
    }
    const std::string stem = fmt::format("cone-{}-system-{}", triangles_, number_);
    write(bench_.systems_dir / (stem + ".mtx"),
          [&](const std::string& path) { return Eigen::saveMarket(lower, path, Eigen::Symmetric); });
    write(bench_.systems_dir / (stem + "-rhs.mtx"),
          [&](const std::string& path) { return Eigen::saveMarketVector(rhs, path); });
  }

 private:
  template <class Save>
  void write(const std::filesystem::path& target, const Save& save)
  {
    detail::PendingFile file(target);
    if (!save(file.temp_path().string())) {
      throw std::runtime_error(fmt::format("{}: cannot write the Newton system", target.string()));
    }
    file.commit();
    written_.push_back(target);
  }

  const BenchOptions& bench_;
  int triangles_;
  std::vector<std::filesystem::path>& written_;
  int number_ = 0;
};

}  // namespace

void check_bench_options(const BenchOptions& bench)
{
  for (double dpi : bench.pattern_dpi) {
    if (!(dpi >= 10.0 && dpi <= 2400.0)) {
      throw InputError(fmt::format("--pattern-dpi: must be in [10, 2400], got {}", dpi));
    }
  }
  for (int number : bench.write_systems) {
    if (number < 1) {
      throw InputError(fmt::format("--write-systems: systems are numbered from 1, got {}", number));
    }
  }
  if (!bench.write_systems.empty() && !std::filesystem::is_directory(bench.systems_dir)) {
    throw InputError(fmt::format("--systems-dir: {} is not a directory", bench.systems_dir.string()));
  }
}

double bench_triangle_area_mm2(int triangles, double working_area_mm)
{
  // The mesher uses n x n cells of two triangles each.
  const int cells = std::max(1, static_cast<int>(std::lround(std::sqrt(triangles / 2.0))));
  const double side = working_area_mm / cells;
  return 0.5 * side * side * (1.0 + 1e-9);
}

std::vector<BenchRow> run_bench(const std::vector<int>& triangle_targets,
                                const std::filesystem::path& config_dir,
                                const std::function<void(const BenchRow&)>& on_row,
                                const SimulationSettings& settings, const BenchOptions& bench)
{
  const MaterialProfile material = resolve_material("pe-1mm", config_dir);
  const MachineProfile machine = resolve_machine("paper-former", config_dir);
  check_bench_options(bench);
  std::vector<BenchRow> rows;
  for (int target : triangle_targets) {
    BenchRow row;
    const auto started = Clock::now();
    auto setup = make_forming_setup(make_truncated_cone(30.0, 10.0, 20.0, 128, machine), machine,
                                    bench_triangle_area_mm2(target, machine.working_area_x_mm));
    row.triangles = static_cast<int>(setup->sheet.triangles.rows());
    std::optional<PostFormingOptions> post;
    if (bench.plan_stages) {
      post.emplace();
      post->texture.grid = true;
      post->pattern.dpi = bench.pattern_dpi.empty() ? 300.0 : bench.pattern_dpi.front();
      post->pattern.threads = settings.threads;
      post->title = "bench cone";
    }
    PlanPipeline pipeline(setup, material, settings, post);
    SystemWriter writer(bench, row.triangles, row.systems_written);
    if (!bench.write_systems.empty()) {
      pipeline.set_system_observer(&writer);
    }
    row.setup_seconds = std::chrono::duration<double>(Clock::now() - started).count();
    const SimulationResult result = pipeline.simulate();
    row.total_seconds = std::chrono::duration<double>(Clock::now() - started).count();
    if (PostFormingStages* stages_plan = pipeline.post_forming()) {
      const PatternTexture& texture = stages_plan->texture(setup->mold);  // resolved before the run
      for (double dpi : bench.pattern_dpi) {
        PatternOptions options = stages_plan->options().pattern;
        options.dpi = dpi;
        const auto pattern_started = Clock::now();
        const Pattern pattern =
            compute_pattern(result.formed, setup->mold, *setup->distance, texture, options);
        row.pattern_seconds.push_back(std::chrono::duration<double>(Clock::now() - pattern_started).count());
        row.pattern_dpi.push_back(dpi);
        row.pattern_width_px.push_back(pattern.width_px);
        row.pattern_passes.push_back(pattern.passes);
      }
      // The stages write their files as in `plan`; the bench keeps only the times.
      const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                        fmt::format("thermoform-bench-{}-{}", ::getpid(), row.triangles);
      std::filesystem::create_directories(dir);
      const PostFormingResult stages = pipeline.write_post_forming(dir, result);
      std::error_code ignored;
      std::filesystem::remove_all(dir, ignored);
      row.post_forming = stages;
      const double simulated = result.loading.seconds + result.vacuum.seconds;
      row.pockets_share = simulated > 0.0 ? stages.pockets_seconds / simulated : 0.0;
      row.max_area_ratio = result.max_area_ratio;
    }
    row.loading_seconds = result.loading.seconds;
    row.vacuum_seconds = result.vacuum.seconds;
    row.loading_iterations = result.loading.newton_iterations;
    row.vacuum_iterations = result.vacuum.newton_iterations;
    row.factorizations = result.loading.factorizations + result.vacuum.factorizations;
    row.factorization_seconds = result.loading.factorization_seconds + result.vacuum.factorization_seconds;
    row.factorization_flops = result.loading.factorization_flops + result.vacuum.factorization_flops;
    row.krylov_iterations = result.loading.krylov_iterations + result.vacuum.krylov_iterations;
    row.back_solves = result.loading.back_solves + result.vacuum.back_solves;
    row.assemblies = result.loading.assemblies + result.vacuum.assemblies;
    row.energy_evaluations = result.loading.energy_evaluations + result.vacuum.energy_evaluations;
    row.plastic_stress_evaluations = result.plastic_stress_evaluations;
    row.attached_fraction = result.attached_fraction;
    row.converged = result.converged;
    row.systems_solved = bench.write_systems.empty() ? 0 : writer.systems_solved();
    row.peak_rss_mb = peak_rss_mb();
    rows.push_back(row);
    if (on_row) {
      on_row(row);
    }
  }
  return rows;
}

std::vector<FactorizationRow> run_factorization_bench(
    const std::vector<int>& triangle_targets, const std::filesystem::path& config_dir, int repetitions,
    const std::function<void(const FactorizationRow&)>& on_row)
{
  const MachineProfile machine = resolve_machine("paper-former", config_dir);
  std::vector<FactorizationRow> rows;
  for (int target : triangle_targets) {
    const SheetMesh sheet = make_sheet_mesh(machine.working_area_x_mm, machine.working_area_y_mm,
                                            bench_triangle_area_mm2(target, machine.working_area_x_mm));
    const auto vertices = static_cast<int>(sheet.rest_mm.rows());
    FactorizationRow row = time_factorizations(random_sheet_system(sheet.triangles, vertices, 1e-3, 1),
                                               std::max(1, repetitions));
    row.triangles = static_cast<int>(sheet.triangles.rows());
    rows.push_back(row);
    if (on_row) {
      on_row(row);
    }
  }
  return rows;
}

std::string factorization_table_header()
{
  return markdown_table_header({{"triangles"},
                                {"dofs"},
                                {"L entries (scalar / blocks)"},
                                {"Mflop (scalar / blocks)"},
                                {"scalar ms, 1 / 2 threads"},
                                {"vertex blocks ms, 1 / 2 threads (kernel)"},
                                {"portable kernel ms, 1 / 2 threads"},
                                {"back-solve ms (scalar / blocks / portable kernel)"},
                                {"solutions differ by"}});
}

std::string factorization_table_row(const FactorizationRow& r)
{
  return fmt::format(
      "| {} | {} | {} / {} | {:.1f} / {:.1f} | {:.2f} / {:.2f} | {:.2f} / {:.2f} ({}) | {:.2f} / {:.2f} | "
      "{:.2f} / {:.2f} / {:.2f} | {:.1e} |\n",
      r.triangles, r.dofs, r.scalar_entries, r.block_entries, 1e-6 * r.scalar_flops, 1e-6 * r.block_flops,
      r.scalar_ms[0], r.scalar_ms[1], r.block_ms[0], r.block_ms[1], base::name_of(r.block_kernel),
      r.portable_block_ms[0], r.portable_block_ms[1], r.scalar_solve_ms, r.block_solve_ms,
      r.portable_block_solve_ms, r.solution_difference);
}

std::string bench_growth_lines(const std::vector<int>& sizes, const std::vector<BenchRow>& rows)
{
  std::string lines;
  const std::size_t count = std::min(sizes.size(), rows.size());
  for (std::size_t k = 1; k < count; ++k) {
    if (sizes[k] == sizes[k - 1] || sizes[k] <= 0 || sizes[k - 1] <= 0) {
      continue;
    }
    const double log_size = std::log(static_cast<double>(sizes[k]) / sizes[k - 1]);
    const auto slope = [log_size](double from, double to) {
      return from > 0.0 && to > 0.0 ? fmt::format("{:.2f}", std::log(to / from) / log_size)
                                    : std::string("-");
    };
    const BenchRow& a = rows[k - 1];
    const BenchRow& b = rows[k];
    lines += fmt::format(
        "growth from {} to {} (log-log slope): total time {}, factorising time {}, factorised flops {}, "
        "assemblies {}\n",
        sizes[k - 1], sizes[k], slope(a.total_seconds, b.total_seconds),
        slope(a.factorization_seconds, b.factorization_seconds),
        slope(a.factorization_flops, b.factorization_flops),
        slope(static_cast<double>(a.assemblies), static_cast<double>(b.assemblies)));
  }
  return lines.empty() ? lines : "\n" + lines;  // a blank line after the table
}

std::string core_round_trip_line(int threads)
{
  if (threads < 2) {
    return {};
  }
  const CoreRoundTrip trip = measure_core_round_trip();
  return fmt::format(
      "a cache line from this thread to the helper's core and back: {:.0f} ns ({} round trips)\n\n",
      trip.nanoseconds, trip.round_trips);
}

std::string bench_table_header(const BenchOptions& bench)
{
  std::vector<TableColumn> columns{{"triangles"},
                                   {"setup s"},
                                   {"loading s"},
                                   {"vacuum s"},
                                   {"total s"},
                                   {"Newton it. (load/vac)"},
                                   {"factorisations"},
                                   {"factorising s (ms each)"},
                                   {"factorised Gflop (Gflop/s)"},
                                   {"Krylov it."},
                                   {"back-solves"},
                                   {"assemblies (+ energy only)"},
                                   {"plastic stress evaluations"},
                                   {"attached"},
                                   {"converged", ColumnAlign::centre},
                                   {"peak RSS MB"}};
  if (bench.plan_stages) {
    for (const char* name : {"pockets s (share)", "pockets raw/kept", "vents", "vents s", "vented model s",
                             "outputs s", "max A'/A", "colour error s", "preview render s", "formed.glb s"}) {
      columns.push_back({name});
    }
    for (double dpi : bench.pattern_dpi) {
      columns.push_back({fmt::format("pattern {:g} dpi s (px, passes)", dpi)});
    }
  }
  return markdown_table_header(columns);
}

std::string bench_table_row(const BenchRow& r, const BenchOptions& bench)
{
  std::string line = fmt::format(
      "| {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {}/{} | {} | {:.2f} ({:.1f}) | {:.1f} ({:.1f}) | {} | {} | "
      "{} (+{}) | {} | {:.4f} | {} | {} |",
      r.triangles, r.setup_seconds, r.loading_seconds, r.vacuum_seconds, r.total_seconds,
      r.loading_iterations, r.vacuum_iterations, r.factorizations, r.factorization_seconds,
      r.factorizations > 0 ? 1e3 * r.factorization_seconds / r.factorizations : 0.0,
      1e-9 * r.factorization_flops,
      r.factorization_seconds > 0.0 ? 1e-9 * r.factorization_flops / r.factorization_seconds : 0.0,
      r.krylov_iterations, r.back_solves, r.assemblies, r.energy_evaluations, r.plastic_stress_evaluations,
      r.attached_fraction, r.converged ? "yes" : "no", r.peak_rss_mb);
  if (bench.plan_stages) {
    line += fmt::format(
        " {:.3f} ({:.2f} %) | {}/{} | {} | {:.3f} | {:.3f} | {:.3f} | {:.2f} | {:.3f} | {:.3f} | {:.3f} |",
        r.post_forming.pockets_seconds, 100.0 * r.pockets_share, r.post_forming.pockets_raw,
        r.post_forming.pockets_kept, r.post_forming.vent_count, r.post_forming.vents_seconds,
        r.post_forming.vented_model_seconds, r.post_forming.outputs_seconds, r.max_area_ratio,
        r.post_forming.color_error_seconds, r.post_forming.preview_seconds, r.post_forming.gltf_seconds);
    for (std::size_t k = 0; k < r.pattern_seconds.size(); ++k) {
      line +=
          fmt::format(" {:.3f} ({}, {}) |", r.pattern_seconds[k], r.pattern_width_px[k], r.pattern_passes[k]);
    }
  }
  return line + "\n";
}

}  // namespace thermoform::sim
