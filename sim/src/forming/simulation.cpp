#include "forming/simulation.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

#include "thermoform/sim/errors.hpp"

#include "distance/distance_cache.hpp"
#include "energies/bending_energy.hpp"
#include "energies/contact_energy.hpp"
#include "energies/membrane_energy.hpp"
#include "energies/plasticity.hpp"
#include "energies/pressure_energy.hpp"
#include "parallel/parallel_for.hpp"

namespace thermoform::sim {

namespace {

using Clock = std::chrono::steady_clock;

double triangle_area(const Positions3& x, const Triangles& tris, Eigen::Index t)
{
  const Eigen::Vector3d a = x.row(tris(t, 0));
  const Eigen::Vector3d b = x.row(tris(t, 1));
  const Eigen::Vector3d c = x.row(tris(t, 2));
  return 0.5 * (b - a).cross(c - a).norm();
}

// Keeps every free vertex's update shorter than a fraction of its distance to
// the target: the ball of that radius holds no surface, so the straight
// segment cannot cross the mold (no tunnelling, and the attach bisection
// always brackets d = h0/2).
class DistanceStepLimiter : public StepLimiter {
 public:
  DistanceStepLimiter(DistanceCache& cache, double fraction, double min_move_mm)
      : cache_(cache), fraction_(fraction), min_move_mm_(min_move_mm)
  {
  }

  double max_step(const Positions3& x, const Positions3& direction, const std::vector<char>& fixed) override
  {
    const int n = static_cast<int>(x.rows());
    std::vector<char> refresh(static_cast<std::size_t>(n), 0);
    bool any = false;
    for (int v = 0; v < n; ++v) {
      if (fixed[static_cast<std::size_t>(v)] != 0) {
        continue;
      }
      const double move = direction.row(v).norm();
      const Eigen::Vector3d p = x.row(v).transpose();
      if (move > fraction_ * cache_.unsigned_lower_bound(v, p) && !cache_.exact_at(v, p)) {
        refresh[static_cast<std::size_t>(v)] = 1;
        any = true;
      }
    }
    if (any) {
      cache_.update(x, refresh, std::numeric_limits<double>::infinity());
    }
    double alpha = 1.0;
    for (int v = 0; v < n; ++v) {
      if (fixed[static_cast<std::size_t>(v)] != 0) {
        continue;
      }
      const double move = direction.row(v).norm();
      if (move <= 0.0) {
        continue;
      }
      const double allowed =
          fraction_ * std::max(cache_.unsigned_lower_bound(v, x.row(v).transpose()), min_move_mm_);
      alpha = std::min(alpha, allowed / move);
    }
    return alpha;
  }

 private:
  DistanceCache& cache_;
  double fraction_;
  double min_move_mm_;
};

}  // namespace

struct Simulation::State {
  SheetMesh sheet;
  const CollisionTarget& target;
  MaterialProfile material;
  MachineProfile machine;
  SimulationSettings settings;
  int vertex_count = 0;
  double half_thickness_mm = 0.5;
  double mean_edge_mm = 1.0;
  double mean_vertex_area_mm2 = 1.0;

  Positions3 x;
  std::vector<char> fixed;
  std::vector<int> attached_step;
  std::vector<Eigen::Matrix2d> plastic;
  std::vector<char> plastic_frozen;  // every corner was fixed before the last update
  int step = 0;
  double clip_height_mm = 0.0;
  double pressure_pa = 0.0;
  int fallbacks = 0;
  long long plastic_stress_evaluations = 0;
  bool loading_done = false;
  bool vacuum_done = false;

  DistanceCache cache;
  MembraneEnergy membrane;
  PressureEnergy pressure;
  ContactEnergy contact;
  FrictionEnergy friction;
  NewtonSolver solver;
  Hinges hinges;
  std::unique_ptr<BendingEnergy> bending;
  PlasticityParameters plasticity;
  StageStats loading;
  StageStats vacuum;
  double last_residual_n = 0.0;
  int blowup_step = -1;  // the hold step rolled back because a region took off, -1: none
  double blowup_move_mm = 0.0;
  Eigen::Vector3d blowup_at_mm = Eigen::Vector3d::Zero();

  [[nodiscard]] double tolerance_n(double pressure) const;
  [[nodiscard]] std::vector<char> free_mask() const;
  /// Free vertices joined to the clamped rim by a path of free vertices.
  [[nodiscard]] std::vector<char> pulled_by_clip() const;
  std::vector<std::vector<int>> neighbours;  // per vertex, the vertices sharing an edge
  void plastic_update();
  void record(StageStats& stats, const NewtonStats& newton);

  State(SheetMesh sheet_in, const CollisionTarget& target_in, MaterialProfile material_in,
        MachineProfile machine_in, SimulationSettings settings_in)
      : sheet(std::move(sheet_in)),
        target(target_in),
        material(std::move(material_in)),
        machine(std::move(machine_in)),
        settings(settings_in),
        vertex_count(static_cast<int>(sheet.rest_mm.rows())),
        half_thickness_mm(0.5 * material.thickness_mm),
        cache(target, vertex_count, settings.threads),
        membrane(sheet, material, settings.membrane, residual_stiffness_of(settings)),
        pressure(sheet.triangles),
        contact(cache, material.repulsion_n_per_m3 * 1e-9, half_thickness_mm, vertex_count),
        friction(material.friction, settings.friction_smoothing_mm, vertex_count),
        solver(sheet.triangles, vertex_count,
               NewtonSettings{.max_iterations = settings.max_newton_iterations,
                              .threads = settings.threads,
                              .linear_solve = settings.linear_solve,
                              .factorization = factorization_of(settings),
                              .block_kernel = block_kernel_of(settings)})
  {
  }
};

namespace {

// Finds the point on [from, to] where the signed distance is h0/2 by
// bisection; d(from) >= h0/2 > d(to) and the segment does not cross the mold
// (the step limiter guarantees it).
Eigen::Vector3d attach_point(const CollisionTarget& target, const Eigen::Vector3d& from,
                             const Eigen::Vector3d& to, double half_thickness_mm)
{
  double lo = 0.0;  // d(lo) >= h0/2
  double hi = 1.0;  // d(hi) < h0/2
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (target.nearest(from + mid * (to - from)).signed_distance_mm >= half_thickness_mm) {
      lo = mid;
    } else {
      hi = mid;
    }
    if ((hi - lo) * (to - from).norm() < 1e-6) {
      break;
    }
  }
  return from + lo * (to - from);
}

// Fixes every free vertex that came within h0/2 of the mold during the last
// Newton update at the point where d = h0/2 on its segment (Sec. 4.1.3, 4).
// The segment is walked by conservative advancement (steps no longer than
// the distance to the h0/2 shell plus a small overshoot), so a vertex cannot
// tunnel through a thin part of the mold whatever the Newton step length.
class AttachHook : public IterateHook {
 public:
  AttachHook(DistanceCache& cache, double half_thickness_mm, int step, std::vector<int>& attached_step,
             std::vector<int>& newly)
      : cache_(cache),
        half_thickness_mm_(half_thickness_mm),
        step_(step),
        attached_step_(attached_step),
        newly_(newly)
  {
  }

  bool after_iterate(const Positions3& previous, Positions3& x, std::vector<char>& fixed) override
  {
    const int n = static_cast<int>(x.rows());
    const CollisionTarget& target = cache_.target();
    const double overshoot = 0.05 * half_thickness_mm_;
    bool changed = false;
    for (int v = 0; v < n; ++v) {
      if (fixed[static_cast<std::size_t>(v)] != 0) {
        continue;
      }
      const Eigen::Vector3d to = x.row(v).transpose();
      if (cache_.distance_lower_bound(v, to) >= half_thickness_mm_) {
        continue;  // provably never within h0/2 on the way
      }
      Eigen::Vector3d q = previous.row(v).transpose();
      double d =
          cache_.exact_at(v, q) ? cache_.sample(v).signed_distance_mm : target.nearest(q).signed_distance_mm;
      for (int i = 0; i < 1000; ++i) {
        const double remaining = (to - q).norm();
        const double advance = std::max(d - half_thickness_mm_, 0.0) + overshoot;
        const Eigen::Vector3d next =
            advance >= remaining ? to : Eigen::Vector3d(q + advance / remaining * (to - q));
        const SurfaceSample& s = cache_.refresh(v, next);
        if (s.signed_distance_mm < half_thickness_mm_) {
          x.row(v) = attach_point(target, q, next, half_thickness_mm_).transpose();
          fixed[static_cast<std::size_t>(v)] = 1;
          attached_step_[static_cast<std::size_t>(v)] = step_;
          newly_.push_back(v);
          changed = true;
          break;
        }
        if (next == to) {
          break;
        }
        q = next;
        d = s.signed_distance_mm;
      }
    }
    return changed;
  }

 private:
  DistanceCache& cache_;
  double half_thickness_mm_;
  int step_;
  std::vector<int>& attached_step_;
  std::vector<int>& newly_;
};

Eigen::VectorXd lumped_areas(const Positions3& x, const Triangles& tris)
{
  Eigen::VectorXd m = Eigen::VectorXd::Zero(x.rows());
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    const double a = triangle_area(x, tris, t) / 3.0;
    for (int c = 0; c < 3; ++c) {
      m[tris(t, c)] += a;
    }
  }
  return m;
}

}  // namespace

Simulation::Simulation(SheetMesh sheet, const CollisionTarget& target, MaterialProfile material,
                       MachineProfile machine, SimulationSettings settings)
{
  if (sheet.rest_mm.rows() == 0 || sheet.triangles.rows() == 0) {
    throw InputError("sheet mesh: no triangles");
  }
  state_ =
      std::make_unique<State>(std::move(sheet), target, std::move(material), std::move(machine), settings);
  State& s = *state_;
  const int n = s.vertex_count;
  s.x.resize(n, 3);
  s.x.leftCols<2>() = s.sheet.rest_mm;
  s.clip_height_mm = s.machine.sheet_start_height_mm;
  s.x.col(2).setConstant(s.clip_height_mm);
  s.fixed.assign(s.sheet.clamped.begin(), s.sheet.clamped.end());
  s.attached_step.assign(static_cast<std::size_t>(n), -1);
  s.plastic.assign(static_cast<std::size_t>(s.sheet.triangles.rows()), Eigen::Matrix2d::Identity());
  s.plastic_frozen.assign(static_cast<std::size_t>(s.sheet.triangles.rows()), 0);
  if (s.settings.bending_stiffness_n_mm > 0.0) {
    s.hinges = make_hinges(s.sheet.triangles);
    s.bending = std::make_unique<BendingEnergy>(s.hinges, s.sheet, s.settings.bending_stiffness_n_mm);
    s.solver.set_bending(s.bending.get());
  }
  s.neighbours.assign(static_cast<std::size_t>(n), {});
  for (Eigen::Index t = 0; t < s.sheet.triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      s.neighbours[static_cast<std::size_t>(s.sheet.triangles(t, k))].push_back(
          s.sheet.triangles(t, (k + 1) % 3));
      s.neighbours[static_cast<std::size_t>(s.sheet.triangles(t, (k + 1) % 3))].push_back(
          s.sheet.triangles(t, k));
    }
  }
  s.plasticity.stiffness_pa =
      s.material.youngs_modulus_pa / (1.0 - s.material.poisson_ratio * s.material.poisson_ratio);
  s.plasticity.poisson_ratio = s.material.poisson_ratio;
  s.plasticity.membrane = s.settings.membrane;
  s.plasticity.residual_stiffness = residual_stiffness_of(s.settings);
  s.plasticity.yield_stress_pa = s.material.yield_stress_pa;
  s.plasticity.hardening_pa = s.material.hardening_pa;
  double edges = 0.0;
  double area = 0.0;
  for (Eigen::Index t = 0; t < s.sheet.triangles.rows(); ++t) {
    area += s.membrane.rest_area_mm2(static_cast<int>(t));
    edges += std::sqrt(2.0 * s.membrane.rest_area_mm2(static_cast<int>(t)));
  }
  s.mean_edge_mm = edges / static_cast<double>(s.sheet.triangles.rows());
  s.mean_vertex_area_mm2 = area / n;
}

Simulation::~Simulation() = default;

const Positions3& Simulation::positions_mm() const
{
  return state_->x;
}

double Simulation::State::tolerance_n(double pressure) const
{
  // The step's force scale: the yield tension over an edge plus the pressure
  // load on one vertex (N).
  const double yield_force = material.yield_stress_pa * 1e-6 * material.thickness_mm * mean_edge_mm;
  const double pressure_force = pressure * 1e-6 * mean_vertex_area_mm2;
  return settings.residual_relative * (yield_force + pressure_force);
}

std::vector<char> Simulation::State::pulled_by_clip() const
{
  std::vector<char> pulled(fixed.size(), 0);
  std::vector<int> queue;
  for (int v = 0; v < vertex_count; ++v) {
    if (sheet.clamped[static_cast<std::size_t>(v)] != 0) {
      pulled[static_cast<std::size_t>(v)] = 1;
      queue.push_back(v);
    }
  }
  for (std::size_t head = 0; head < queue.size(); ++head) {
    for (int w : neighbours[static_cast<std::size_t>(queue[head])]) {
      if (pulled[static_cast<std::size_t>(w)] == 0 && fixed[static_cast<std::size_t>(w)] == 0) {
        pulled[static_cast<std::size_t>(w)] = 1;
        queue.push_back(w);
      }
    }
  }
  return pulled;
}

std::vector<char> Simulation::State::free_mask() const
{
  std::vector<char> mask(fixed.size());
  for (std::size_t v = 0; v < fixed.size(); ++v) {
    mask[v] = fixed[v] == 0 ? 1 : 0;
  }
  return mask;
}

void Simulation::State::plastic_update()
{
  const int count = static_cast<int>(sheet.triangles.rows());
  struct Tally {
    int fallbacks = 0;
    long long stress_evaluations = 0;
  };
  std::vector<Tally> per_piece(static_cast<std::size_t>(std::max(1, settings.threads)));
  parallel_for(count, settings.threads, [&](int begin, int end, int piece) {
    Tally local;
    for (int t = begin; t < end; ++t) {
      if (plastic_frozen[static_cast<std::size_t>(t)] != 0) {
        continue;  // F has not changed since the last update
      }
      Matrix32d edges;
      edges.col(0) = (x.row(sheet.triangles(t, 1)) - x.row(sheet.triangles(t, 0))).transpose();
      edges.col(1) = (x.row(sheet.triangles(t, 2)) - x.row(sheet.triangles(t, 0))).transpose();
      const PlasticStep result =
          update_plastic(edges * membrane.rest_inverse(t), plastic[static_cast<std::size_t>(t)], plasticity);
      if (result.yielded && !result.area_preserving) {
        ++local.fallbacks;
      }
      local.stress_evaluations += result.stress_evaluations;
      bool all_fixed = true;
      for (int c = 0; c < 3; ++c) {
        all_fixed = all_fixed && fixed[static_cast<std::size_t>(sheet.triangles(t, c))] != 0;
      }
      plastic_frozen[static_cast<std::size_t>(t)] = all_fixed ? 1 : 0;
    }
    per_piece[static_cast<std::size_t>(piece)] = local;
  });
  for (const Tally& t : per_piece) {
    fallbacks += t.fallbacks;
    plastic_stress_evaluations += t.stress_evaluations;
  }
  membrane.set_plastic(plastic);
}

void Simulation::State::record(StageStats& stats, const NewtonStats& newton)
{
  ++stats.steps;
  stats.newton_iterations += newton.iterations;
  stats.factorizations += newton.factorizations;
  stats.krylov_iterations += newton.krylov_iterations;
  stats.back_solves += newton.back_solves;
  stats.assemblies += newton.assemblies;
  stats.energy_evaluations += newton.energy_evaluations;
  stats.factorization_seconds += newton.factorization_seconds;
  stats.factorization_flops += newton.factorization_flops;
  stats.max_residual_n = std::max(stats.max_residual_n, newton.residual_n);
  stats.converged = stats.converged && newton.converged;
  last_residual_n = newton.residual_n;
}

void Simulation::notify(Stage stage, const std::vector<int>& newly)
{
  const State& s = *state_;
  const StepState step{stage, s.step, s.pressure_pa, s.x, s.attached_step, std::span<const int>(newly)};
  for (StepObserver* observer : observers_) {
    observer->on_step(step);
  }
}

void Simulation::set_system_observer(SystemObserver* observer)
{
  state_->solver.set_system_observer(observer);
}

void Simulation::check_cancel() const
{
  if (cancel_ != nullptr && cancel_->load()) {
    throw Cancelled();
  }
}

void Simulation::report(double fraction, std::string_view stage) const
{
  if (progress_) {
    progress_(std::clamp(fraction, 0.0, 1.0), stage);
  }
}

void Simulation::run_loading()
{
  State& s = *state_;
  if (s.loading_done) {
    return;
  }
  const auto started = Clock::now();
  const long long queries_before = s.cache.query_count();
  const double z_start = s.clip_height_mm;
  const double z_end = s.half_thickness_mm;  // the sheet's mid-surface when its underside lies on the bed
  const bool rough = s.material.surface == MoldSurface::rough;
  const double inf = std::numeric_limits<double>::infinity();
  report(0.0, "loading");

  // Before the first contact the flat sheet only translates: no solve needed.
  for (int i = 0; i < 20; ++i) {
    const std::vector<char> mask = s.free_mask();
    s.cache.update(s.x, mask, inf);
    double min_distance = inf;
    for (int v = 0; v < s.vertex_count; ++v) {
      if (mask[static_cast<std::size_t>(v)] != 0) {
        min_distance = std::min(min_distance, s.cache.sample(v).signed_distance_mm);
      }
    }
    const double drop =
        std::min(min_distance - s.half_thickness_mm - s.settings.loading_step_mm, s.clip_height_mm - z_end);
    if (!(drop > 1e-6)) {
      break;
    }
    s.x.col(2).array() -= drop;
    s.clip_height_mm -= drop;
  }

  DistanceStepLimiter limiter(s.cache, s.settings.step_fraction, 0.01 * s.material.thickness_mm);
  std::vector<TriangleEnergy*> triangle_terms{&s.membrane};
  std::vector<VertexEnergy*> vertex_terms;
  if (!rough) {
    vertex_terms = {&s.contact, &s.friction};
  }
  while (s.clip_height_mm > z_end + 1e-9) {
    check_cancel();
    ++s.step;
    const double drop = std::min(s.settings.loading_step_mm, s.clip_height_mm - z_end);
    s.clip_height_mm -= drop;
    std::vector<char> mask = s.free_mask();
    // Lagged per step: M (one-third one-ring area), the normal force and tangent plane for friction.
    if (!rough) {
      s.contact.set_lumped_area(lumped_areas(s.x, s.sheet.triangles));
      s.contact.set_active(mask);
      s.contact.prepare(s.x);
      s.friction.clear();
      for (int v = 0; v < s.vertex_count; ++v) {
        const Eigen::Vector3d p = s.x.row(v).transpose();
        const double lambda = s.contact.normal_force_n(v, p);
        if (lambda > 0.0) {
          s.friction.set_lagged(v, lambda, s.cache.sample(v).normal, p);
        }
      }
    }
    // Predictor: the clip moves down; free vertices follow as far as they can
    // without coming within h0/2 of the mold. Only those the clip still pulls:
    // a free region enclosed by held vertices (the sheet over a dent on a
    // rough mold) is not dragged down with it, or it would be pushed onto the
    // dent floor before the dent could trap its air.
    s.cache.update(s.x, mask, s.half_thickness_mm + drop);
    const std::vector<char> pulled = s.pulled_by_clip();
    for (int v = 0; v < s.vertex_count; ++v) {
      if (s.sheet.clamped[static_cast<std::size_t>(v)] != 0) {
        s.x(v, 2) -= drop;
      } else if (mask[static_cast<std::size_t>(v)] != 0 && pulled[static_cast<std::size_t>(v)] != 0) {
        const Eigen::Vector3d p = s.x.row(v).transpose();
        double move = drop;
        if (s.cache.exact_at(v, p)) {
          move = std::clamp(s.cache.sample(v).signed_distance_mm - s.half_thickness_mm, 0.0, drop);
        }
        s.x(v, 2) -= move;
      }
    }
    std::vector<int> newly;
    AttachHook hook(s.cache, s.half_thickness_mm, s.step, s.attached_step, newly);
    s.solver.settings().residual_tolerance_n = s.tolerance_n(0.0);
    const NewtonStats newton = s.solver.solve(s.x, s.fixed, triangle_terms, vertex_terms,
                                              rough ? nullptr : &limiter, rough ? &hook : nullptr);
    s.record(s.loading, newton);
    s.plastic_update();
    notify(Stage::loading, newly);
    report(0.5 * (z_start - s.clip_height_mm) / std::max(z_start - z_end, 1e-9), "loading");
  }
  s.friction.clear();
  s.loading.seconds = std::chrono::duration<double>(Clock::now() - started).count();
  s.loading.distance_queries = s.cache.query_count() - queries_before;
  s.loading_done = true;
}

void Simulation::run_vacuum()
{
  State& s = *state_;
  run_loading();
  if (s.vacuum_done) {
    return;
  }
  const auto started = Clock::now();
  const long long queries_before = s.cache.query_count();
  report(0.5, "vacuum");
  // Vertices resting on the mold after loading are held there from now on.
  std::vector<int> touching;
  {
    const std::vector<char> mask = s.free_mask();
    s.cache.update(s.x, mask, s.half_thickness_mm);
    for (int v = 0; v < s.vertex_count; ++v) {
      const Eigen::Vector3d p = s.x.row(v).transpose();
      if (mask[static_cast<std::size_t>(v)] != 0 && s.cache.exact_at(v, p) &&
          s.cache.sample(v).signed_distance_mm < s.half_thickness_mm) {
        s.fixed[static_cast<std::size_t>(v)] = 1;
        s.attached_step[static_cast<std::size_t>(v)] = s.step + 1;
        touching.push_back(v);
      }
    }
  }
  s.pressure.set_reference(Eigen::Vector3d(0.0, 0.0, s.clip_height_mm));
  const std::vector<TriangleEnergy*> triangle_terms{&s.membrane, &s.pressure};
  const std::vector<VertexEnergy*> vertex_terms;
  const int ramp = std::max(1, s.settings.pressure_ramp_steps);
  const double p0 = std::min(s.settings.initial_pressure_pa, s.machine.max_pressure_pa);
  const double p_max = s.machine.max_pressure_pa;
  int idle = 0;
  for (int k = 0; k < ramp + s.settings.max_hold_steps; ++k) {
    check_cancel();
    ++s.step;
    s.pressure_pa = k < ramp - 1 ? p0 * std::pow(p_max / p0, static_cast<double>(k) / (ramp - 1)) : p_max;
    s.pressure.set_pressure_pa(s.pressure_pa);
    std::vector<int> newly;
    if (k == 0) {
      newly = touching;
    }
    AttachHook hook(s.cache, s.half_thickness_mm, s.step, s.attached_step, newly);
    s.solver.settings().residual_tolerance_n = s.tolerance_n(s.pressure_pa);
    // Snapshot for undoing a hold step in which a region takes off (below).
    const bool guarded = k >= ramp;
    const Positions3 before = guarded ? s.x : Positions3();
    const std::vector<char> fixed_before = guarded ? s.fixed : std::vector<char>();
    const std::vector<int> attached_before = guarded ? s.attached_step : std::vector<int>();
    const double residual_before = s.last_residual_n;
    const NewtonStats newton = s.solver.solve(s.x, s.fixed, triangle_terms, vertex_terms, nullptr, &hook);
    s.record(s.vacuum, newton);
    if (guarded) {
      // Creep at full pressure moves vertices by tenths of a millimetre per
      // step. A region whose triangles inverted inside a pocket is pushed
      // outward by the pressure instead, and the plastic update lets it grow
      // faster every step without bound. Keep the step before it took off.
      Eigen::Index worst = 0;
      const double move = (s.x - before).rowwise().norm().maxCoeff(&worst);
      if (move > s.settings.blowup_move_factor * s.material.thickness_mm) {
        s.blowup_step = s.step;
        s.blowup_move_mm = move;
        s.blowup_at_mm = before.row(worst).transpose();
        s.x = before;
        s.fixed = fixed_before;
        s.attached_step = attached_before;
        s.last_residual_n = residual_before;  // the result is the previous step's
        break;
      }
    }
    s.plastic_update();
    notify(Stage::vacuum, newly);
    const bool all_attached = std::none_of(s.fixed.begin(), s.fixed.end(), [](char f) { return f == 0; });
    report(0.5 + 0.5 * static_cast<double>(k + 1) / (ramp + s.settings.max_hold_steps), "vacuum");
    if (all_attached) {
      break;
    }
    if (k >= ramp - 1) {
      idle = newly.empty() ? idle + 1 : 0;
      if (idle >= s.settings.idle_hold_steps) {
        break;
      }
    }
  }
  s.vacuum.seconds = std::chrono::duration<double>(Clock::now() - started).count();
  s.vacuum.distance_queries = s.cache.query_count() - queries_before;
  s.vacuum_done = true;
  report(1.0, "vacuum");
}

SimulationResult Simulation::finish()
{
  State& s = *state_;
  SimulationResult r;
  r.formed.sheet = s.sheet;
  r.formed.positions_mm = s.x;
  r.formed.attached_step = s.attached_step;
  const auto tcount = s.sheet.triangles.rows();
  r.formed.area_ratio.resize(tcount);
  r.formed.thickness_mm.resize(tcount);
  for (Eigen::Index t = 0; t < tcount; ++t) {
    const double ratio =
        triangle_area(s.x, s.sheet.triangles, t) / s.membrane.rest_area_mm2(static_cast<int>(t));
    r.formed.area_ratio[t] = ratio;
    // Volume conservation: h A = h0 A0.
    r.formed.thickness_mm[t] = s.material.thickness_mm / ratio;
  }
  r.loading = s.loading;
  r.vacuum = s.vacuum;
  r.converged = s.loading.converged && s.vacuum.converged;
  r.final_residual_n = s.last_residual_n;
  r.final_pressure_pa = s.pressure_pa;
  int free_vertices = 0;
  int attached = 0;
  for (int v = 0; v < s.vertex_count; ++v) {
    if (s.sheet.clamped[static_cast<std::size_t>(v)] == 0) {
      ++free_vertices;
      attached += s.attached_step[static_cast<std::size_t>(v)] >= 0 ? 1 : 0;
    }
  }
  r.attached_fraction = free_vertices > 0 ? static_cast<double>(attached) / free_vertices : 0.0;
  r.max_area_ratio = tcount > 0 ? r.formed.area_ratio.maxCoeff() : 0.0;
  r.min_thickness_mm = tcount > 0 ? r.formed.thickness_mm.minCoeff() : 0.0;
  r.area_preserving_fallbacks = s.fallbacks;
  r.plastic_stress_evaluations = s.plastic_stress_evaluations;
  if (!r.converged) {
    r.warnings.push_back("Newton did not reach the force tolerance in every step (max residual " +
                         std::to_string(std::max(s.loading.max_residual_n, s.vacuum.max_residual_n)) + " N)");
  }
  if (s.blowup_step >= 0) {
    r.warnings.push_back(fmt::format(
        "vacuum hold stopped at step {}: the free sheet near ({:.1f}, {:.1f}, {:.1f}) mm moved {:.1f} mm "
        "in one step at full pressure (a pocket region inverted and was blowing up); the result is the "
        "step before",
        s.blowup_step, s.blowup_at_mm.x(), s.blowup_at_mm.y(), s.blowup_at_mm.z(), s.blowup_move_mm));
  }
  if (attached < free_vertices) {
    r.warnings.push_back(std::to_string(free_vertices - attached) + " of " + std::to_string(free_vertices) +
                         " free sheet vertices did not attach at the maximum pressure of " +
                         std::to_string(static_cast<long long>(s.machine.max_pressure_pa)) + " Pa");
  }
  return r;
}

SimulationResult Simulation::run()
{
  run_loading();
  run_vacuum();
  return finish();
}

}  // namespace thermoform::sim
