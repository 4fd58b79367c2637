#include "pipeline/solver_comparison.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "thermoform/sim/plan_options.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "mesh/mold_loader.hpp"
#include "mesh/mold_shapes.hpp"
#include "pipeline/plan_pipeline.hpp"

namespace thermoform::sim {

namespace {

// The 99th percentile of `values` once sorted (0 when empty).
double p99_of_sorted(const std::vector<double>& values)
{
  return values.empty() ? 0.0
                        : values[static_cast<std::size_t>(0.99 * static_cast<double>(values.size() - 1))];
}

DistanceSummary summarise(std::vector<double> distances)
{
  DistanceSummary s;
  s.points = static_cast<int>(distances.size());
  if (distances.empty()) {
    return s;
  }
  std::sort(distances.begin(), distances.end());
  s.max_mm = distances.back();
  s.p99_mm = p99_of_sorted(distances);
  return s;
}

double attached_fraction(const FormedSheet& f)
{
  int free = 0;
  int attached = 0;
  for (std::size_t v = 0; v < f.attached_step.size(); ++v) {
    if (f.sheet.clamped[v] == 0) {
      ++free;
      attached += f.attached_step[v] >= 0 ? 1 : 0;
    }
  }
  return free > 0 ? static_cast<double>(attached) / free : 0.0;
}

}  // namespace

FormingDifference compare_formings(const FormedSheet& tested, const FormedSheet& reference,
                                   double thickness_mm, double bed_height_mm)
{
  if (tested.positions_mm.rows() != reference.positions_mm.rows() ||
      tested.sheet.triangles.rows() != reference.sheet.triangles.rows() ||
      tested.sheet.triangles != reference.sheet.triangles) {
    throw std::invalid_argument("compare_formings: the two formings are of different sheet meshes");
  }
  const Eigen::Index vertices = reference.positions_mm.rows();
  std::vector<double> min_area_ratio(static_cast<std::size_t>(vertices), 1e300);
  for (Eigen::Index t = 0; t < reference.sheet.triangles.rows(); ++t) {
    for (int c = 0; c < 3; ++c) {
      double& m = min_area_ratio[static_cast<std::size_t>(reference.sheet.triangles(t, c))];
      m = std::min(m, reference.area_ratio[t]);
    }
  }
  std::vector<double> model;
  std::vector<double> bed;
  std::vector<double> webs;
  for (Eigen::Index v = 0; v < vertices; ++v) {
    const auto k = static_cast<std::size_t>(v);
    if (reference.sheet.clamped[k] != 0) {
      continue;
    }
    const double d = (tested.positions_mm.row(v) - reference.positions_mm.row(v)).norm();
    if (min_area_ratio[k] < 1.0 || reference.attached_step[k] < 0) {
      webs.push_back(d);
    } else if (reference.positions_mm(v, 2) < bed_height_mm) {
      bed.push_back(d);
    } else {
      model.push_back(d);
    }
  }
  // The thickness h0 A / A' is compared where the sheet is stretched. In a fold (A'/A < 1, the same
  // rule that puts its vertices in the webs) a hundredth of a millimetre changes a crushed triangle's
  // area, and so its "thickness", by tens of percent; the fold's area is compared instead.
  std::vector<double> thickness;
  std::vector<double> folded_area;
  for (Eigen::Index t = 0; t < reference.thickness_mm.size(); ++t) {
    if (reference.area_ratio[t] < 1.0) {
      folded_area.push_back(std::abs(tested.area_ratio[t] - reference.area_ratio[t]));
    } else {
      thickness.push_back(std::abs(tested.thickness_mm[t] - reference.thickness_mm[t]));
    }
  }
  FormingDifference out;
  out.on_model = summarise(std::move(model));
  out.on_bed = summarise(std::move(bed));
  out.webs = summarise(std::move(webs));
  std::sort(thickness.begin(), thickness.end());
  std::sort(folded_area.begin(), folded_area.end());
  out.thickness_p99_of_h0 = p99_of_sorted(thickness) / thickness_mm;
  out.folded_triangles = static_cast<int>(folded_area.size());
  out.folded_area_p99 = p99_of_sorted(folded_area);
  out.attached_fraction = attached_fraction(tested);
  out.reference_attached_fraction = attached_fraction(reference);
  return out;
}

VentDifference compare_vents(const std::vector<VentPoint>& tested, const std::vector<VentPoint>& reference)
{
  VentDifference out;
  out.vents = static_cast<int>(tested.size());
  out.reference_vents = static_cast<int>(reference.size());
  for (const VentPoint& r : reference) {
    const VentPoint* nearest = nullptr;
    double distance = std::numeric_limits<double>::infinity();
    for (const VentPoint& t : tested) {
      const double d = (t.position_mm - r.position_mm).norm();
      if (d < distance) {
        distance = d;
        nearest = &t;
      }
    }
    out.max_moved_mm = std::max(out.max_moved_mm, distance);
    out.max_volume_relative =
        nearest == nullptr
            ? std::numeric_limits<double>::infinity()
            : std::max(out.max_volume_relative, std::abs(nearest->pocket_volume_mm3 - r.pocket_volume_mm3) /
                                                    std::max(r.pocket_volume_mm3, 1e-12));
  }
  return out;
}

SimulationSettings reference_settings(SimulationSettings settings)
{
  settings.linear_solve = LinearSolve::direct;
  settings.residual_relative /= 100.0;
  settings.max_newton_iterations = 1000;
  const SimulationSettings defaults;
  settings.loading_step_mm = defaults.loading_step_mm;
  settings.pressure_ramp_steps = defaults.pressure_ramp_steps;
  return settings;
}

std::vector<SolverComparisonRow> run_solver_comparison(
    const std::vector<int>& triangle_targets, const std::filesystem::path& config_dir,
    const std::function<void(const SolverComparisonRow&)>& on_row, const SimulationSettings& settings,
    bool other_cases, const std::vector<std::filesystem::path>& models)
{
  using Clock = std::chrono::steady_clock;
  const MaterialProfile material = resolve_material("pe-1mm", config_dir);
  const MachineProfile machine = resolve_machine("paper-former", config_dir);
  std::vector<SolverComparisonRow> rows;
  const auto compare = [&](const std::string& name, Mold mold, double max_triangle_area_mm2) {
    const auto setup = make_forming_setup(std::move(mold), machine, max_triangle_area_mm2);
    SolverComparisonRow row;
    row.case_name = name;
    row.triangles = static_cast<int>(setup->sheet.triangles.rows());
    // The air-pocket tracker follows each forming, so the vents can be compared too.
    PostFormingOptions post;
    post.texture.grid = true;
    const auto form = [&](const SimulationSettings& s, double& seconds, std::vector<VentPoint>& vents) {
      PlanPipeline pipeline(setup, material, s, post);
      const auto started = Clock::now();
      SimulationResult result = pipeline.simulate();
      seconds = std::chrono::duration<double>(Clock::now() - started).count();
      for (const Vent& v : pipeline.pockets_and_vents(result).vent_plan.vents) {
        vents.push_back(VentPoint{v.position_mm, v.pocket_volume_mm3});
      }
      return result;
    };
    std::vector<VentPoint> tested_vents;
    std::vector<VentPoint> reference_vents;
    const SimulationResult tested = form(settings, row.seconds, tested_vents);
    const SimulationResult reference =
        form(reference_settings(settings), row.reference_seconds, reference_vents);
    row.vents = compare_vents(tested_vents, reference_vents);
    row.newton_iterations = tested.loading.newton_iterations + tested.vacuum.newton_iterations;
    row.reference_newton_iterations =
        reference.loading.newton_iterations + reference.vacuum.newton_iterations;
    row.factorizations = tested.loading.factorizations + tested.vacuum.factorizations;
    row.reference_factorizations = reference.loading.factorizations + reference.vacuum.factorizations;
    row.converged = tested.converged;
    row.reference_converged = reference.converged;
    // The bed is the mold's base plane z = 0; attached sheet rests h0/2 above it.
    row.difference =
        compare_formings(tested.formed, reference.formed, material.thickness_mm, material.thickness_mm);
    rows.push_back(row);
    if (on_row) {
      on_row(row);
    }
  };
  for (int target : triangle_targets) {
    compare("cone", make_truncated_cone(30.0, 10.0, 20.0, 128, machine),
            bench_triangle_area_mm2(target, machine.working_area_x_mm));
  }
  if (other_cases) {
    const double plan_mesh_mm2 = PlanOptions{}.max_triangle_area_mm2;
    compare("dent block", make_block_with_dents(40.0, 40.0, 15.0, {Dent{0.0, 0.0, 8.0, 2.0}}, machine),
            plan_mesh_mm2);
    const std::filesystem::path tile = config_dir / "examples" / "tile.obj";
    if (std::filesystem::exists(tile)) {
      compare("example tile", load_mold(tile, MoldLoadOptions{}, machine), plan_mesh_mm2);
    }
  }
  for (const std::filesystem::path& model : models) {
    compare(model.filename().string(), load_mold(model, MoldLoadOptions{}, machine),
            PlanOptions{}.max_triangle_area_mm2);
  }
  return rows;
}

std::string solver_comparison_header()
{
  return "| case | triangles | s (ref.) | Newton it. (ref.) | factorisations (ref.) | converged (ref.) | "
         "on model max / p99 mm | on bed max / p99 mm | webs max / p99 mm | thickness p99 % h0 | "
         "folds: triangles, area p99 % | attached (ref.) | vents (ref.) | vent moved mm | pocket volume % |\n"
         "|---|---:|---:|---:|---:|:---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
}

std::string solver_comparison_row(const SolverComparisonRow& r)
{
  const FormingDifference& d = r.difference;
  return fmt::format(
      "| {} | {} | {:.2f} ({:.2f}) | {} ({}) | {} ({}) | {} ({}) | {:.4f} / {:.4f} | {:.4f} / {:.4f} | "
      "{:.3f} / "
      "{:.3f} "
      "| {:.3f} | {}, {:.2f} | {:.4f} ({:.4f}) | {} ({}) | {:.2f} | {:.2f} |\n",
      r.case_name, r.triangles, r.seconds, r.reference_seconds, r.newton_iterations,
      r.reference_newton_iterations, r.factorizations, r.reference_factorizations, r.converged ? "yes" : "no",
      r.reference_converged ? "yes" : "no", d.on_model.max_mm, d.on_model.p99_mm, d.on_bed.max_mm,
      d.on_bed.p99_mm, d.webs.max_mm, d.webs.p99_mm, 100.0 * d.thickness_p99_of_h0, d.folded_triangles,
      100.0 * d.folded_area_p99, d.attached_fraction, d.reference_attached_fraction, r.vents.vents,
      r.vents.reference_vents, r.vents.max_moved_mm, 100.0 * r.vents.max_volume_relative);
}

}  // namespace thermoform::sim
