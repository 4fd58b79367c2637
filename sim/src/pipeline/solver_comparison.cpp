#include "pipeline/solver_comparison.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "thermoform/sim/plan_options.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "distance/closest_on_triangle.hpp"
#include "mesh/mold_loader.hpp"
#include "mesh/mold_shapes.hpp"
#include "pipeline/markdown_table.hpp"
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

// Where in the flat sheet (rest coordinates, mm) `forming` has the point that formed nearest to
// `point_mm`, searched over the triangles of `near` (one vertex's two-ring); none when every one of
// them is crushed to a segment.
std::optional<Eigen::Vector2d> rest_point_formed_nearest(const FormedSheet& forming,
                                                         const std::vector<int>& near,
                                                         const Eigen::Vector3d& point_mm)
{
  double best = std::numeric_limits<double>::infinity();
  std::optional<Eigen::Vector2d> rest;
  for (int t : near) {
    const auto tri = forming.sheet.triangles.row(t);
    const Eigen::Vector3d a = forming.positions_mm.row(tri(0)).transpose();
    const Eigen::Vector3d b = forming.positions_mm.row(tri(1)).transpose();
    const Eigen::Vector3d c = forming.positions_mm.row(tri(2)).transpose();
    const Eigen::Vector3d q = detail::closest_on_triangle(point_mm, a, b, c).point;
    const double d = (q - point_mm).squaredNorm();
    if (!(d < best)) {
      continue;
    }
    // Barycentric weights of q, which lies on the triangle (Ericson 3.4).
    const Eigen::Vector3d e0 = b - a;
    const Eigen::Vector3d e1 = c - a;
    const Eigen::Vector3d e2 = q - a;
    const double d00 = e0.dot(e0);
    const double d01 = e0.dot(e1);
    const double d11 = e1.dot(e1);
    const double det = d00 * d11 - d01 * d01;
    if (!(det > 0.0)) {
      continue;  // a triangle crushed to a segment has no interior to interpolate in
    }
    const double wb = (d11 * e2.dot(e0) - d01 * e2.dot(e1)) / det;
    const double wc = (d00 * e2.dot(e1) - d01 * e2.dot(e0)) / det;
    best = d;
    rest = (1.0 - wb - wc) * forming.sheet.rest_mm.row(tri(0)).transpose() +
           wb * forming.sheet.rest_mm.row(tri(1)).transpose() +
           wc * forming.sheet.rest_mm.row(tri(2)).transpose();
  }
  return rest;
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
  std::vector<int> model_vertices;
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
      model_vertices.push_back(static_cast<int>(v));
    }
  }
  // The pattern: a point of the model gets the colour printed where the sheet point that forms onto
  // it rests. For each reference vertex on the model, that rest point in the tested forming against
  // the vertex's own. Two solves that differ by a sliver along a stretched wall differ less in the
  // print, by about the distance over the linear stretch.
  std::vector<std::vector<int>> vertex_triangles(static_cast<std::size_t>(vertices));
  for (Eigen::Index t = 0; t < reference.sheet.triangles.rows(); ++t) {
    for (int c = 0; c < 3; ++c) {
      vertex_triangles[static_cast<std::size_t>(reference.sheet.triangles(t, c))].push_back(
          static_cast<int>(t));
    }
  }
  std::vector<double> pattern;
  std::vector<int> near;
  for (int v : model_vertices) {
    near.clear();
    for (int t : vertex_triangles[static_cast<std::size_t>(v)]) {
      for (int c = 0; c < 3; ++c) {
        const auto& ring = vertex_triangles[static_cast<std::size_t>(reference.sheet.triangles(t, c))];
        near.insert(near.end(), ring.begin(), ring.end());
      }
    }
    std::sort(near.begin(), near.end());
    near.erase(std::unique(near.begin(), near.end()), near.end());
    const std::optional<Eigen::Vector2d> rest =
        rest_point_formed_nearest(tested, near, reference.positions_mm.row(v).transpose());
    if (rest) {
      pattern.push_back((*rest - reference.sheet.rest_mm.row(v).transpose()).norm());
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
  out.pattern = summarise(std::move(pattern));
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
  return markdown_table_header({{"case", ColumnAlign::left},
                                {"triangles"},
                                {"s (ref.)"},
                                {"Newton it. (ref.)"},
                                {"factorisations (ref.)"},
                                {"converged (ref.)", ColumnAlign::centre},
                                {"on model max / p99 mm"},
                                {fmt::format("pattern max / p99 px ({:.0f} dpi)", PlanOptions{}.dpi)},
                                {"on bed max / p99 mm"},
                                {"webs max / p99 mm"},
                                {"thickness p99 % h0"},
                                {"folds: triangles, area p99 %"},
                                {"attached (ref.)"},
                                {"vents (ref.)"},
                                {"vent moved mm"},
                                {"pocket volume %"}});
}

std::string solver_comparison_row(const SolverComparisonRow& r)
{
  const FormingDifference& d = r.difference;
  const double px_per_mm = PlanOptions{}.dpi / 25.4;
  return fmt::format(
      "| {} | {} | {:.2f} ({:.2f}) | {} ({}) | {} ({}) | {} ({}) | {:.4f} / {:.4f} | {:.3f} / {:.3f} | "
      "{:.4f} / {:.4f} | {:.3f} / {:.3f} | {:.3f} | {}, {:.2f} | {:.4f} ({:.4f}) | {} ({}) | {:.2f} | {:.2f} "
      "|\n",
      r.case_name, r.triangles, r.seconds, r.reference_seconds, r.newton_iterations,
      r.reference_newton_iterations, r.factorizations, r.reference_factorizations, r.converged ? "yes" : "no",
      r.reference_converged ? "yes" : "no", d.on_model.max_mm, d.on_model.p99_mm,
      px_per_mm * d.pattern.max_mm, px_per_mm * d.pattern.p99_mm, d.on_bed.max_mm, d.on_bed.p99_mm,
      d.webs.max_mm, d.webs.p99_mm, 100.0 * d.thickness_p99_of_h0, d.folded_triangles,
      100.0 * d.folded_area_p99, d.attached_fraction, d.reference_attached_fraction, r.vents.vents,
      r.vents.reference_vents, r.vents.max_moved_mm, 100.0 * r.vents.max_volume_relative);
}

}  // namespace thermoform::sim
