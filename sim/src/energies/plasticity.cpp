#include "energies/plasticity.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <boost/math/tools/toms748_solve.hpp>
#include <cmath>

#include "energies/membrane_energy.hpp"

namespace thermoform::sim {

double von_mises(const Eigen::Matrix2d& stress)
{
  const double tr = stress.trace();
  return std::sqrt(std::max(0.0, tr * tr - 3.0 * stress.determinant()));
}

double yield_stress_pa(const Eigen::Matrix2d& plastic, const PlasticityParameters& parameters)
{
  return parameters.yield_stress_pa +
         parameters.hardening_pa * (plastic.transpose() * plastic - Eigen::Matrix2d::Identity()).norm();
}

namespace {

struct Candidate {
  Eigen::Matrix2d plastic;
  double excess_pa = 0.0;  // sigma_v - sigma_y
  double von_mises_pa = 0.0;
  double yield_pa = 0.0;
};

}  // namespace

PlasticStep update_plastic(const Matrix32d& deformation, Eigen::Matrix2d& plastic,
                           const PlasticityParameters& parameters)
{
  PlasticStep step;
  const Matrix32d fe = deformation * plastic.inverse();
  step.von_mises_pa = von_mises(membrane_stress(fe, parameters.stiffness_pa, parameters.poisson_ratio,
                                                parameters.membrane, parameters.residual_stiffness));
  step.yield_stress_pa = yield_stress_pa(plastic, parameters);
  if (step.von_mises_pa <= step.yield_stress_pa) {
    return step;
  }
  step.yielded = true;
  // F_e = U S V^T: V and S^2 from the eigen-decomposition of F_e^T F_e.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(fe.transpose() * fe);
  const Eigen::Matrix2d v = eigen.eigenvectors();
  const Eigen::Vector2d stretch = eigen.eigenvalues().cwiseMax(1e-300).cwiseSqrt();
  const double area_factor = 1.0 / std::sqrt(stretch.x() * stretch.y());
  const Eigen::Matrix2d old_plastic = plastic;

  const auto evaluate = [&](double gamma, bool area_preserving) {
    const double scale = area_preserving ? area_factor : 1.0;
    const Eigen::Vector2d power(std::pow(scale * stretch.x(), gamma), std::pow(scale * stretch.y(), gamma));
    Candidate c;
    c.plastic = v * power.asDiagonal() * v.transpose() * old_plastic;
    const Matrix32d elastic = deformation * c.plastic.inverse();
    c.von_mises_pa = von_mises(membrane_stress(elastic, parameters.stiffness_pa, parameters.poisson_ratio,
                                               parameters.membrane, parameters.residual_stiffness));
    c.yield_pa = yield_stress_pa(c.plastic, parameters);
    c.excess_pa = c.von_mises_pa - c.yield_pa;
    ++step.stress_evaluations;
    return c;
  };

  Candidate high = evaluate(1.0, true);
  if (high.excess_pa > 0.0) {
    step.area_preserving = false;
    high = evaluate(1.0, false);
  }
  const auto converged = [&](const Candidate& c) {
    return std::abs(c.excess_pa) <= parameters.relative_tolerance * c.yield_pa;
  };
  // The root of sigma_v - sigma_y in gamma, bracketed by 0 (yielding) and 1 (high.excess <= 0). TOMS 748
  // (Boost.Math: secant, then inverse cubic steps, kept in the bracket) needs 5-8 evaluations where
  // bisection to the same tolerance needs about 30; the candidate closest to the yield surface is kept.
  // The paper's membrane keeps the bisection: its compressed skirt turns a gamma 1e-10 off into a
  // different path (a vacuum step at the Newton cap, the cone moved 2.9 mm), and `--membrane paper`
  // is there to reproduce the paper exactly (docs/notes/plastic-update-root-search.md).
  Candidate best = high;
  step.gamma = 1.0;
  if (parameters.membrane == MembraneModel::relaxed && !converged(best)) {
    Candidate closest = best;
    const auto excess = [&](double gamma) {
      Candidate c = evaluate(gamma, step.area_preserving);
      if (std::abs(c.excess_pa) < std::abs(closest.excess_pa)) {
        closest = c;
        step.gamma = gamma;
      }
      return c.excess_pa;
    };
    using NoThrow = boost::math::policies::policy<
        boost::math::policies::domain_error<boost::math::policies::ignore_error>,
        boost::math::policies::evaluation_error<boost::math::policies::ignore_error>>;
    std::uintmax_t max_evaluations = 60;
    const double excess_at_zero = step.von_mises_pa - step.yield_stress_pa;
    (void)boost::math::tools::toms748_solve(
        excess, 0.0, 1.0, excess_at_zero, high.excess_pa,
        [&](double lo, double hi) { return converged(closest) || hi - lo < 1e-16; }, max_evaluations,
        NoThrow());
    best = closest;
  }
  if (!converged(best)) {
    // The paper's membrane, and the fallback (not reached in practice): bisection, as robust as it is slow.
    double lo = 0.0;
    double hi = 1.0;
    for (int i = 0; i < 200 && !converged(best); ++i) {
      const double mid = 0.5 * (lo + hi);
      best = evaluate(mid, step.area_preserving);
      if (best.excess_pa > 0.0) {
        lo = mid;
      } else {
        hi = mid;
      }
      step.gamma = mid;
      if (hi - lo < 1e-16) {
        break;
      }
    }
    if (!converged(best)) {
      step.gamma = hi;
      best = evaluate(hi, step.area_preserving);
    }
  }
  plastic = best.plastic;
  step.von_mises_pa = best.von_mises_pa;
  step.yield_stress_pa = best.yield_pa;
  return step;
}

}  // namespace thermoform::sim
