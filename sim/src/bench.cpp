#include "thermoform/sim/bench.hpp"

#include <fmt/format.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>

#include "thermoform/sim/mold_distance.hpp"
#include "thermoform/sim/mold_shapes.hpp"
#include "thermoform/sim/profile_loader.hpp"
#include "thermoform/sim/sheet_mesher.hpp"
#include "thermoform/sim/simulation.hpp"

namespace thermoform::sim {

namespace {

using Clock = std::chrono::steady_clock;

long peak_rss_mb()
{
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024;  // Linux reports kilobytes
}

}  // namespace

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
                                const SimulationSettings& settings)
{
  const MaterialProfile material = resolve_material("pe-1mm", config_dir);
  const MachineProfile machine = resolve_machine("paper-former", config_dir);
  std::vector<BenchRow> rows;
  for (int target : triangle_targets) {
    BenchRow row;
    const auto started = Clock::now();
    const Mold cone = make_truncated_cone(30.0, 10.0, 20.0, 128, machine);
    const MoldDistance distance(cone);
    SheetMesh sheet = make_sheet_mesh(machine.working_area_x_mm, machine.working_area_y_mm,
                                      bench_triangle_area_mm2(target, machine.working_area_x_mm));
    row.triangles = static_cast<int>(sheet.triangles.rows());
    Simulation simulation(std::move(sheet), distance, material, machine, settings);
    row.setup_seconds = std::chrono::duration<double>(Clock::now() - started).count();
    const SimulationResult result = simulation.run();
    row.total_seconds = std::chrono::duration<double>(Clock::now() - started).count();
    row.loading_seconds = result.loading.seconds;
    row.vacuum_seconds = result.vacuum.seconds;
    row.loading_iterations = result.loading.newton_iterations;
    row.vacuum_iterations = result.vacuum.newton_iterations;
    row.factorizations = result.loading.factorizations + result.vacuum.factorizations;
    row.attached_fraction = result.attached_fraction;
    row.converged = result.converged;
    row.peak_rss_mb = peak_rss_mb();
    rows.push_back(row);
    if (on_row) {
      on_row(row);
    }
  }
  return rows;
}

std::string bench_table_header()
{
  return "| triangles | setup s | loading s | vacuum s | total s | Newton it. (load/vac) | factorisations | "
         "attached | converged | peak RSS MB |\n"
         "|---:|---:|---:|---:|---:|---:|---:|---:|:---:|---:|\n";
}

std::string bench_table_row(const BenchRow& r)
{
  return fmt::format("| {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {}/{} | {} | {:.4f} | {} | {} |\n",
                     r.triangles, r.setup_seconds, r.loading_seconds, r.vacuum_seconds, r.total_seconds,
                     r.loading_iterations, r.vacuum_iterations, r.factorizations, r.attached_fraction,
                     r.converged ? "yes" : "no", r.peak_rss_mb);
}

}  // namespace thermoform::sim
