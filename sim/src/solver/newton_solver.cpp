#include "solver/newton_solver.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <optional>

#include "parallel/parallel_for.hpp"
#include "solver/sparse_slot.hpp"

namespace thermoform::sim {

namespace {

bool triangle_skipped(int t, const Triangles& triangles, const std::vector<char>& fixed)
{
  return fixed[static_cast<std::size_t>(triangles(t, 0))] != 0 &&
         fixed[static_cast<std::size_t>(triangles(t, 1))] != 0 &&
         fixed[static_cast<std::size_t>(triangles(t, 2))] != 0;
}

bool hinge_fixed(int h, const Hinges& hinges, const std::vector<char>& fixed)
{
  for (int k = 0; k < 4; ++k) {
    if (fixed[static_cast<std::size_t>(hinges(h, k))] == 0) {
      return false;
    }
  }
  return true;
}

}  // namespace

template <class Slots>
void NewtonSolver::ElementScatter::build(Eigen::Index elements, int n, const Slots& slots, int split)
{
  for (int part = 0; part < 2; ++part) {
    start_[part].assign(1, 0);
    entries_[part].clear();
  }
  std::vector<int> element(static_cast<std::size_t>(n) * static_cast<std::size_t>(n));
  for (Eigen::Index e = 0; e < elements; ++e) {
    slots(e, element.data());
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < n; ++c) {
        const int at = element[static_cast<std::size_t>(n * c + r)];
        if (at >= 0) {
          entries_[at < split ? 0 : 1].push_back({n * c + r, at});
        }
      }
    }
    for (int part = 0; part < 2; ++part) {
      start_[part].push_back(static_cast<int>(entries_[part].size()));
    }
  }
}

void NewtonSolver::ElementScatter::add(Eigen::Index e, const double* local, double* values, int part) const
{
  const std::vector<int>& start = start_[part];
  const Entry* entries = entries_[part].data();
  for (int k = start[static_cast<std::size_t>(e)]; k < start[static_cast<std::size_t>(e) + 1]; ++k) {
    values[entries[k].slot] += local[entries[k].entry];
  }
}

NewtonSolver::NewtonSolver(const Triangles& triangles, int vertex_count, NewtonSettings settings)
    : triangles_(triangles), vertex_count_(vertex_count), settings_(settings)
{
  const auto tcount = static_cast<std::size_t>(triangles.rows());
  vertex_slots_.resize(static_cast<std::size_t>(vertex_count) * 9);
  triangle_value_.resize(tcount);
  triangle_gradient_.resize(tcount);
  triangle_hessian_.resize(tcount);
  vertex_value_.resize(static_cast<std::size_t>(vertex_count));
  vertex_gradient_.resize(static_cast<std::size_t>(vertex_count));
  vertex_hessian_.resize(static_cast<std::size_t>(vertex_count));
  gradient_.resize(3 * vertex_count);
}

void NewtonSolver::set_bending(const BendingEnergy* bending)
{
  bending_ = bending;
  pattern_fixed_.clear();  // the pattern changes: rebuild at the next solve
  const auto count = static_cast<std::size_t>(bending != nullptr ? bending->hinges().rows() : 0);
  hinge_value_.assign(count, 0.0);
  hinge_gradient_.resize(count);
  hinge_hessian_.resize(count);
}

void NewtonSolver::rebuild(const std::vector<char>& fixed)
{
  // The system holds only the vertices free at the start of a solve: attached
  // vertices would otherwise keep their (zero) couplings in the symbolic
  // factorisation and cost fill-in for nothing.
  pattern_fixed_ = fixed;
  dof_index_.assign(static_cast<std::size_t>(3 * vertex_count_), -1);
  int dofs = 0;
  for (int v = 0; v < vertex_count_; ++v) {
    if (fixed[static_cast<std::size_t>(v)] == 0) {
      for (int i = 0; i < 3; ++i) {
        dof_index_[static_cast<std::size_t>(3 * v + i)] = dofs++;
      }
    }
  }
  // The lower triangle only (both factorisations read no more): per free vertex b, the free
  // vertices a >= b it is coupled to (itself, the corners of its triangles and hinges), each
  // coupling a dense 3 x 3 block, of which the diagonal one keeps its lower half. Dofs follow the
  // vertex order, so sorted vertex lists are sorted rows and a block's column holds its rows one
  // after another: the matrix and every slot follow from the vertex graph without triplets or a
  // search per entry.
  std::vector<std::vector<int>> coupled(static_cast<std::size_t>(vertex_count_));
  const auto is_free = [&](int v) { return fixed[static_cast<std::size_t>(v)] == 0; };
  const auto couple = [&](int a, int b) {
    if (a >= b && is_free(a) && is_free(b)) {
      coupled[static_cast<std::size_t>(b)].push_back(a);
    }
  };
  for (int v = 0; v < vertex_count_; ++v) {
    couple(v, v);
  }
  for (Eigen::Index t = 0; t < triangles_.rows(); ++t) {
    for (int m = 0; m < 3; ++m) {
      for (int n = 0; n < 3; ++n) {
        couple(triangles_(t, m), triangles_(t, n));
      }
    }
  }
  const Eigen::Index hinge_count = bending_ != nullptr ? bending_->hinges().rows() : 0;
  for (Eigen::Index h = 0; h < hinge_count; ++h) {
    for (int m = 0; m < 4; ++m) {
      for (int n = 0; n < 4; ++n) {
        couple(bending_->hinges()(h, m), bending_->hinges()(h, n));
      }
    }
  }
  std::vector<int> outer(static_cast<std::size_t>(dofs) + 1, 0);
  for (int v = 0; v < vertex_count_; ++v) {
    auto& list = coupled[static_cast<std::size_t>(v)];
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    if (is_free(v)) {
      const int first = dof_index_[static_cast<std::size_t>(3 * v)];
      for (int j = 0; j < 3; ++j) {
        outer[static_cast<std::size_t>(first + j) + 1] = (3 - j) + 3 * (static_cast<int>(list.size()) - 1);
      }
    }
  }
  for (int col = 0; col < dofs; ++col) {
    outer[static_cast<std::size_t>(col) + 1] += outer[static_cast<std::size_t>(col)];
  }
  std::vector<int> inner(static_cast<std::size_t>(outer.back()));
  for (int v = 0; v < vertex_count_; ++v) {
    if (!is_free(v)) {
      continue;
    }
    const int first = dof_index_[static_cast<std::size_t>(3 * v)];
    for (int j = 0; j < 3; ++j) {
      int k = outer[static_cast<std::size_t>(first + j)];
      for (const int a : coupled[static_cast<std::size_t>(v)]) {
        for (int i = a == v ? j : 0; i < 3; ++i) {
          inner[static_cast<std::size_t>(k++)] = dof_index_[static_cast<std::size_t>(3 * a + i)];
        }
      }
    }
  }
  set_pattern(hessian_, dofs, dofs, outer, inner, 0.0);
  // Slot of entry (3a + i, 3b + j) of the lower triangle (-1 above it): column 3b + j's start,
  // then the diagonal block's rows from j, then a's place among b's couplings (`place`, found
  // once per block by place_of).
  const auto place_of = [&](int a, int b) {
    if (!is_free(a) || !is_free(b) || a <= b) {
      return -1;
    }
    const auto& list = coupled[static_cast<std::size_t>(b)];
    return static_cast<int>(std::lower_bound(list.begin(), list.end(), a) - list.begin());
  };
  const auto slot = [&](int a, int i, int b, int j, int place) {
    if (!is_free(a) || !is_free(b) || a < b || (a == b && i < j)) {
      return -1;
    }
    const int start = outer[static_cast<std::size_t>(dof_index_[static_cast<std::size_t>(3 * b + j)])];
    if (a == b) {
      return start + (i - j);
    }
    return start + (3 - j) + 3 * (place - 1) + i;
  };
  // An element's slots, column-major over its corners' dofs.
  const auto element_slots = [&](const auto& corners, int count, int* out) {
    const int n = 3 * count;
    for (int cn = 0; cn < count; ++cn) {
      for (int rm = 0; rm < count; ++rm) {
        const int a = corners(rm);
        const int b = corners(cn);
        const int place = place_of(a, b);
        for (int j = 0; j < 3; ++j) {
          for (int i = 0; i < 3; ++i) {
            out[n * (3 * cn + j) + 3 * rm + i] = slot(a, i, b, j, place);
          }
        }
      }
    }
  };
  // The factorisation's analysis (its ordering: METIS at 40k triangles) needs only the pattern,
  // so the slot tables are built beside it on a helper.
  std::exception_ptr analysis_error;
  run_two_parts(settings_.threads >= 2, [&](int part) {
    if (part == 0) {
      try {
        analyze_factor();
      } catch (...) {
        analysis_error = std::current_exception();
      }
      return;
    }
    scatter_split_ = static_cast<int>(inner.size() / 2);
    triangle_scatter_.build(
        triangles_.rows(), 9,
        [&](Eigen::Index t, int* out) { element_slots([&](int m) { return triangles_(t, m); }, 3, out); },
        scatter_split_);
    hinge_scatter_.build(
        hinge_count, 12,
        [&](Eigen::Index h, int* out) {
          element_slots([&](int m) { return bending_->hinges()(h, m); }, 4, out);
        },
        scatter_split_);
    diagonal_slots_.assign(static_cast<std::size_t>(dofs), -1);
    for (int v = 0; v < vertex_count_; ++v) {
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          vertex_slots_[static_cast<std::size_t>(9 * v + 3 * i + j)] = slot(v, i, v, j, 0);
        }
        const int row = dof_index_[static_cast<std::size_t>(3 * v + i)];
        if (row >= 0) {
          diagonal_slots_[static_cast<std::size_t>(row)] = slot(v, i, v, i, 0);
        }
      }
    }
    slot_row_.resize(static_cast<std::size_t>(hessian_.nonZeros()));
    slot_col_.resize(static_cast<std::size_t>(hessian_.nonZeros()));
    row_vertex_.assign(static_cast<std::size_t>(dofs), 0);
    for (int dof = 0; dof < 3 * vertex_count_; ++dof) {
      if (dof_index_[static_cast<std::size_t>(dof)] >= 0) {
        row_vertex_[static_cast<std::size_t>(dof_index_[static_cast<std::size_t>(dof)])] = dof / 3;
      }
    }
    for (int col = 0; col < dofs; ++col) {
      for (int k = hessian_.outerIndexPtr()[col]; k < hessian_.outerIndexPtr()[col + 1]; ++k) {
        slot_row_[static_cast<std::size_t>(k)] = hessian_.innerIndexPtr()[k];
        slot_col_[static_cast<std::size_t>(k)] = col;
      }
    }
  });
  if (analysis_error) {
    std::rethrow_exception(analysis_error);
  }
  factor_held_ = false;
  ++analyses_;
}

void NewtonSolver::analyze_factor()
{
  if (settings_.factorization == Factorization::vertex_blocks) {
    block_ldlt_.set_kernel(settings_.block_kernel);
    block_ldlt_.analyze(hessian_, settings_.threads);
  } else {
    ldlt_.analyze(hessian_, settings_.threads);
  }
}

bool NewtonSolver::factorize(NewtonStats& stats)
{
  const auto started = std::chrono::steady_clock::now();
  const bool positive = settings_.factorization == Factorization::vertex_blocks
                            ? block_ldlt_.factorize_positive(hessian_)
                            : ldlt_.factorize_positive(hessian_);
  stats.factorization_seconds +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (positive) {
    stats.factorization_flops += settings_.factorization == Factorization::vertex_blocks
                                     ? block_ldlt_.factorization_flops()
                                     : ldlt_.factorization_flops();
  }
  return positive;
}

void NewtonSolver::back_solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) const
{
  if (settings_.factorization == Factorization::vertex_blocks) {
    block_ldlt_.solve(b, x);
  } else {
    x = ldlt_.solve(b);
  }
}

bool NewtonSolver::keeps_pattern(const std::vector<char>& fixed) const
{
  if (settings_.linear_solve != LinearSolve::lagged_pcg || !factor_held_ ||
      pattern_fixed_.size() != fixed.size()) {
    return false;
  }
  std::size_t free_in_pattern = 0;
  std::size_t newly_fixed = 0;
  for (std::size_t v = 0; v < fixed.size(); ++v) {
    if (pattern_fixed_[v] != 0) {
      if (fixed[v] == 0) {
        return false;  // a vertex came free: the pattern has no row for it
      }
      continue;
    }
    ++free_in_pattern;
    newly_fixed += fixed[v] != 0 ? 1 : 0;
  }
  return 10 * newly_fixed <= free_in_pattern;
}

double NewtonSolver::evaluate(const Positions3& x, const std::vector<char>& fixed, Derivatives what)
{
  for (TriangleEnergy* term : *triangle_terms_) {
    term->prepare(x);
  }
  for (VertexEnergy* term : *vertex_terms_) {
    term->prepare(x);
  }
  const int tcount = static_cast<int>(triangles_.rows());
  parallel_for(tcount, settings_.threads, [&](int begin, int end, int /*piece*/) {
    for (int t = begin; t < end; ++t) {
      double value = 0.0;
      triangle_value_[static_cast<std::size_t>(t)] = 0.0;
      if (fixed[static_cast<std::size_t>(triangles_(t, 0))] != 0 &&
          fixed[static_cast<std::size_t>(triangles_(t, 1))] != 0 &&
          fixed[static_cast<std::size_t>(triangles_(t, 2))] != 0) {
        continue;  // a constant of this solve
      }
      Vector9d& g = triangle_gradient_[static_cast<std::size_t>(t)];
      Matrix9d& h = triangle_hessian_[static_cast<std::size_t>(t)];
      if (what != Derivatives::value) {
        g.setZero();
      }
      if (what == Derivatives::hessian) {
        h.setZero();
      }
      for (const TriangleEnergy* term : *triangle_terms_) {
        term->element(t, x, what, true, value, g, h);
      }
      triangle_value_[static_cast<std::size_t>(t)] = value;
    }
  });
  parallel_for(vertex_count_, settings_.threads, [&](int begin, int end, int /*piece*/) {
    for (int v = begin; v < end; ++v) {
      double value = 0.0;
      Eigen::Vector3d& g = vertex_gradient_[static_cast<std::size_t>(v)];
      Eigen::Matrix3d& h = vertex_hessian_[static_cast<std::size_t>(v)];
      g.setZero();
      h.setZero();
      vertex_value_[static_cast<std::size_t>(v)] = 0.0;
      if (fixed[static_cast<std::size_t>(v)] != 0) {
        continue;
      }
      for (const VertexEnergy* term : *vertex_terms_) {
        term->vertex(v, x, what, value, g, h);
      }
      vertex_value_[static_cast<std::size_t>(v)] = value;
    }
  });
  const int hinge_count = bending_ != nullptr ? static_cast<int>(bending_->hinges().rows()) : 0;
  if (hinge_count > 0) {
    const Hinges& hinges = bending_->hinges();
    parallel_for(hinge_count, settings_.threads, [&](int begin, int end, int /*piece*/) {
      for (int h = begin; h < end; ++h) {
        double value = 0.0;
        hinge_value_[static_cast<std::size_t>(h)] = 0.0;
        if (hinge_fixed(h, hinges, fixed)) {
          continue;
        }
        Vector12d& g = hinge_gradient_[static_cast<std::size_t>(h)];
        Matrix12d& hh = hinge_hessian_[static_cast<std::size_t>(h)];
        g.setZero();
        if (what == Derivatives::hessian) {
          hh.setZero();
        }
        bending_->element(h, x, what, value, g, hh);
        hinge_value_[static_cast<std::size_t>(h)] = value;
      }
    });
  }
  // Fixed-order reductions keep the result independent of the thread count.
  double total = 0.0;
  for (double v : hinge_value_) {
    total += v;
  }
  for (double v : triangle_value_) {
    total += v;
  }
  for (double v : vertex_value_) {
    total += v;
  }
  if (what == Derivatives::value) {
    return total;
  }
  gradient_.setZero();
  for (int t = 0; t < tcount; ++t) {
    if (triangle_skipped(t, triangles_, fixed)) {
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      gradient_.segment<3>(3 * triangles_(t, c)) +=
          triangle_gradient_[static_cast<std::size_t>(t)].segment<3>(3 * c);
    }
  }
  for (int v = 0; v < vertex_count_; ++v) {
    gradient_.segment<3>(3 * v) += vertex_gradient_[static_cast<std::size_t>(v)];
  }
  for (int h = 0; h < hinge_count; ++h) {
    if (hinge_fixed(h, bending_->hinges(), fixed)) {
      continue;
    }
    for (int c = 0; c < 4; ++c) {
      gradient_.segment<3>(3 * bending_->hinges()(h, c)) +=
          hinge_gradient_[static_cast<std::size_t>(h)].segment<3>(3 * c);
    }
  }
  if (what == Derivatives::gradient) {
    return total;
  }
  // Each half of the values gets its terms in the serial order: triangles,
  // hinges, vertices, each in index order.
  double* values = hessian_.valuePtr();
  const auto scatter_part = [&](int part) {
    const int begin = part == 0 ? 0 : scatter_split_;
    const int end = part == 0 ? scatter_split_ : static_cast<int>(hessian_.nonZeros());
    std::fill(values + begin, values + end, 0.0);
    for (int t = 0; t < tcount; ++t) {
      if (!triangle_skipped(t, triangles_, fixed)) {
        triangle_scatter_.add(t, triangle_hessian_[static_cast<std::size_t>(t)].data(), values, part);
      }
    }
    for (int h = 0; h < hinge_count; ++h) {
      if (!hinge_fixed(h, bending_->hinges(), fixed)) {
        hinge_scatter_.add(h, hinge_hessian_[static_cast<std::size_t>(h)].data(), values, part);
      }
    }
    for (int v = 0; v < vertex_count_; ++v) {
      if (fixed[static_cast<std::size_t>(v)] != 0) {
        continue;
      }
      const Eigen::Matrix3d& h = vertex_hessian_[static_cast<std::size_t>(v)];
      const int* slots = &vertex_slots_[static_cast<std::size_t>(9 * v)];
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          const int at = slots[3 * i + j];
          if (at >= begin && at < end) {
            values[at] += h(i, j);
          }
        }
      }
    }
  };
  run_two_parts(settings_.threads >= 2 && hessian_.nonZeros() >= kParallelScatterMinValues, scatter_part);
  return total;
}

double NewtonSolver::max_residual(const std::vector<char>& fixed) const
{
  double worst = 0.0;
  for (int v = 0; v < vertex_count_; ++v) {
    if (fixed[static_cast<std::size_t>(v)] == 0) {
      worst = std::max(worst, gradient_.segment<3>(3 * v).norm());
    }
  }
  return worst;
}

void NewtonSolver::apply_fixed(const std::vector<char>& fixed, double shift)
{
  // Vertices fixed during this solve keep their rows: identity, no coupling.
  // Most solves fix none after the pattern was built: then there is nothing to clear.
  bool newly_fixed = false;
  for (std::size_t v = 0; v < fixed.size() && !newly_fixed; ++v) {
    newly_fixed = fixed[v] != 0 && pattern_fixed_[v] == 0;
  }
  double* values = hessian_.valuePtr();
  for (std::size_t k = 0; newly_fixed && k < slot_row_.size(); ++k) {
    const int r = slot_row_[k];
    const int c = slot_col_[k];
    if (fixed[static_cast<std::size_t>(row_vertex_[static_cast<std::size_t>(r)])] != 0 ||
        fixed[static_cast<std::size_t>(row_vertex_[static_cast<std::size_t>(c)])] != 0) {
      values[k] = r == c ? 1.0 : 0.0;
    }
  }
  if (shift > 0.0) {
    for (std::size_t row = 0; row < diagonal_slots_.size(); ++row) {
      if (fixed[static_cast<std::size_t>(row_vertex_[row])] == 0) {
        values[diagonal_slots_[row]] += shift;
      }
    }
  }
}

bool NewtonSolver::try_shift(const std::vector<char>& fixed, const Eigen::VectorXd& rhs, double shift,
                             NewtonStats& stats)
{
  std::copy(assembled_.begin(), assembled_.end(), hessian_.valuePtr());
  apply_fixed(fixed, shift);
  ++stats.factorizations;
  factor_held_ = false;
  if (!factorize(stats)) {
    return false;
  }
  factor_held_ = true;
  ++stats.back_solves;
  back_solve(rhs, trial_step_);
  if (!trial_step_.allFinite() || !(trial_step_.dot(rhs) > 0.0)) {
    return false;
  }
  if (system_observer_ != nullptr) {
    system_observer_->on_system(hessian_, rhs);
  }
  step_.swap(trial_step_);
  return true;
}

bool NewtonSolver::lagged_pcg(const std::vector<char>& fixed, const Eigen::VectorXd& rhs, double forcing,
                              NewtonStats& stats)
{
  // The product uses the current Hessian with the rows of fixed vertices
  // reduced to identity; the preconditioner is the held factor with those rows
  // filtered out (Dirichlet filtering), so the iteration stays in the free
  // subspace even when vertices were fixed after the factor was made.
  std::copy(assembled_.begin(), assembled_.end(), hessian_.valuePtr());
  apply_fixed(fixed, 0.0);
  const Eigen::Index n = rhs.size();
  const auto filter = [&](Eigen::VectorXd& v) {
    for (Eigen::Index row = 0; row < n; ++row) {
      if (fixed[static_cast<std::size_t>(row_vertex_[static_cast<std::size_t>(row)])] != 0) {
        v[row] = 0.0;
      }
    }
  };
  pcg_r_ = rhs;
  filter(pcg_r_);
  const double target = forcing * pcg_r_.norm();
  step_.setZero(n);
  back_solve(pcg_r_, pcg_z_);
  ++stats.back_solves;
  filter(pcg_z_);
  pcg_p_ = pcg_z_;
  double rz = pcg_r_.dot(pcg_z_);
  for (int k = 0; k < settings_.max_krylov_iterations; ++k) {
    pcg_q_.noalias() = hessian_.selfadjointView<Eigen::Lower>() * pcg_p_;
    ++stats.krylov_iterations;
    const double curvature = pcg_p_.dot(pcg_q_);
    if (!(curvature > 0.0) || !(rz > 0.0)) {
      return false;
    }
    const double a = rz / curvature;
    step_.noalias() += a * pcg_p_;
    pcg_r_.noalias() -= a * pcg_q_;
    if (pcg_r_.norm() <= target) {
      return step_.allFinite() && step_.dot(rhs) > 0.0;
    }
    back_solve(pcg_r_, pcg_z_);
    ++stats.back_solves;
    filter(pcg_z_);
    const double rz_next = pcg_r_.dot(pcg_z_);
    pcg_p_ = pcg_z_ + (rz_next / rz) * pcg_p_;
    rz = rz_next;
  }
  return false;
}

std::optional<double> NewtonSolver::factorize_shifted(const std::vector<char>& fixed,
                                                      const Eigen::VectorXd& rhs, double base,
                                                      double mean_diagonal, bool first_iteration,
                                                      NewtonStats& stats)
{
  // The shifts the climb tries, in order: `base` (0: unshifted), then x10 per
  // failure, starting at 1e-8 of the mean diagonal when base is 0. Accepted is
  // the first that gives a positive definite factorisation and a descent
  // step. Positive definiteness of H + mu I only grows with mu, so that index
  // can be found by probing near the last one instead of climbing from the
  // bottom every time; the accepted shift, and so the whole solve, is the
  // same as the climb's.
  std::array<double, 25> candidates{};
  double c = base;
  for (double& candidate : candidates) {
    candidate = c;
    c = c > 0.0 ? c * 10.0 : 1e-8 * mean_diagonal;
  }
  const int last = static_cast<int>(candidates.size()) - 1;
  const auto shift_at = [&](int j) { return candidates[static_cast<std::size_t>(j)]; };
  // The unshifted (or base) matrix first: most iterations need nothing more.
  if (try_shift(fixed, rhs, shift_at(0), stats)) {
    if (first_iteration) {
      climb_hint_ = 0;
    }
    return shift_at(0);
  }
  const int hint = first_iteration ? std::clamp(climb_hint_, 0, last) : 0;
  int accepted = -1;
  if (hint > 1 && try_shift(fixed, rhs, shift_at(hint), stats)) {
    // Bisect between a failing `low` and a working `accepted`, probing just
    // below the hint first: usually this step needs what the last one needed.
    accepted = hint;
    int low = 0;
    int probe = hint - 1;
    while (accepted - low > 1) {
      if (try_shift(fixed, rhs, shift_at(probe), stats)) {
        accepted = probe;
      } else {
        low = probe;
      }
      probe = (low + accepted) / 2;
    }
  } else {
    for (int j = hint > 1 ? hint + 1 : 1; j <= last; ++j) {
      if (try_shift(fixed, rhs, shift_at(j), stats)) {
        accepted = j;
        break;
      }
    }
  }
  if (accepted < 0) {
    return std::nullopt;
  }
  if (first_iteration) {
    climb_hint_ = accepted;
  }
  return shift_at(accepted);
}

NewtonStats NewtonSolver::solve(Positions3& x, std::vector<char>& fixed,
                                const std::vector<TriangleEnergy*>& triangle_terms,
                                const std::vector<VertexEnergy*>& vertex_terms, StepLimiter* limiter,
                                IterateHook* hook)
{
  triangle_terms_ = &triangle_terms;
  vertex_terms_ = &vertex_terms;
  NewtonStats stats;
  const int analyses_before = analyses_;
  if (pattern_fixed_ != fixed && !keeps_pattern(fixed)) {
    rebuild(fixed);
  }
  const int dofs = static_cast<int>(hessian_.rows());
  Eigen::VectorXd rhs(dofs);
  Positions3 direction = Positions3::Zero(vertex_count_, 3);
  Positions3 trial(vertex_count_, 3);
  double shift = 0.0;
  double previous_gradient_norm = 0.0;
  double forcing = settings_.max_forcing;
  // Without a hook nothing moves x or fixes a vertex once a step is taken, so the first trial of
  // each line search is assembled whole: taken, it is the next iteration's system, and its energy
  // is the same sum as the energy alone would be.
  const bool assemble_trials = hook == nullptr;
  std::optional<double> assembled_energy;  // set when the taken trial's system is assembled already
  for (;;) {
    if (!assembled_energy) {
      assembled_energy = evaluate(x, fixed, Derivatives::hessian);
      ++stats.assemblies;
    }
    const double energy = *assembled_energy;
    assembled_energy.reset();
    stats.energy = energy;
    stats.residual_n = max_residual(fixed);
    if (stats.residual_n <= settings_.residual_tolerance_n) {
      stats.converged = true;
      break;
    }
    if (stats.iterations >= settings_.max_iterations) {
      break;
    }
    for (int dof = 0; dof < 3 * vertex_count_; ++dof) {
      const int row = dof_index_[static_cast<std::size_t>(dof)];
      if (row >= 0) {
        rhs[row] = fixed[static_cast<std::size_t>(dof / 3)] != 0 ? 0.0 : -gradient_[dof];
      }
    }
    // Regularise (H + mu I) only when the factorisation is not positive
    // definite: the exact pressure Hessian is indefinite, a flat unstressed
    // membrane has no out-of-plane stiffness.
    double mean_diagonal = 0.0;
    for (int row = 0; row < dofs; ++row) {
      mean_diagonal += std::abs(hessian_.valuePtr()[diagonal_slots_[static_cast<std::size_t>(row)]]);
    }
    mean_diagonal = dofs > 0 ? mean_diagonal / dofs : 1.0;
    if (!(mean_diagonal > 0.0)) {
      mean_diagonal = 1.0;
    }
    assembled_.assign(hessian_.valuePtr(), hessian_.valuePtr() + hessian_.nonZeros());
    double base = shift > 0.0 ? shift * 0.1 : 0.0;
    if (base < 1e-10 * mean_diagonal) {
      base = 0.0;
    }
    bool solved = false;
    if (settings_.linear_solve == LinearSolve::lagged_pcg && factor_held_) {
      // Eisenstat-Walker choice 2 (gamma 0.9, exponent 2) with its safeguard.
      const double gradient_norm = rhs.norm();
      if (previous_gradient_norm > 0.0) {
        const double ratio = gradient_norm / previous_gradient_norm;
        const double safeguard = 0.9 * forcing * forcing;
        forcing =
            std::min(settings_.max_forcing, std::max(0.9 * ratio * ratio, safeguard > 0.1 ? safeguard : 0.0));
      }
      previous_gradient_norm = gradient_norm;
      solved = lagged_pcg(fixed, rhs, forcing, stats);
      if (solved) {
        shift = 0.0;
      }
    }
    if (!solved) {
      const std::optional<double> accepted_shift =
          factorize_shifted(fixed, rhs, base, mean_diagonal, stats.iterations == 0, stats);
      if (!accepted_shift) {
        break;
      }
      shift = *accepted_shift;
      previous_gradient_norm = rhs.norm();
    }
    direction.setZero();
    for (int dof = 0; dof < 3 * vertex_count_; ++dof) {
      const int row = dof_index_[static_cast<std::size_t>(dof)];
      if (row >= 0) {
        direction(dof / 3, dof % 3) = step_[row];
      }
    }
    double alpha = 1.0;
    if (limiter != nullptr) {
      alpha = std::min(1.0, limiter->max_step(x, direction, fixed));
    }
    const double slope = -step_.dot(rhs);  // g . d < 0
    bool accepted = false;
    for (int ls = 0; ls < settings_.max_line_search; ++ls) {
      trial = x + alpha * direction;
      const bool whole = assemble_trials && ls == 0;
      const double trial_energy = evaluate(trial, fixed, whole ? Derivatives::hessian : Derivatives::value);
      ++(whole ? stats.assemblies : stats.energy_evaluations);
      // The small absolute slack absorbs round-off in the energy sum near convergence.
      const double slack = 1e-14 * (std::abs(energy) + 1.0);
      if (trial_energy <= energy + settings_.armijo * alpha * slope + slack) {
        accepted = true;
        if (whole) {
          assembled_energy = trial_energy;
        }
        break;
      }
      alpha *= 0.5;
    }
    ++stats.iterations;
    if (!accepted) {
      break;
    }
    previous_ = x;
    x = trial;
    if (hook != nullptr) {
      hook->after_iterate(previous_, x, fixed);
    }
  }
  stats.analyses = analyses_ - analyses_before;
  triangle_terms_ = nullptr;
  vertex_terms_ = nullptr;
  return stats;
}

}  // namespace thermoform::sim
