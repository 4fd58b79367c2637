#pragma once
// Multiplicative membrane plasticity, Eq. 3-7 of the paper.

#include <Eigen/Core>

#include "energies/energy.hpp"
#include "energies/membrane_energy.hpp"

namespace thermoform::sim {

/// Material constants of the plastic update, all in Pa.
struct PlasticityParameters {
  double stiffness_pa = 1.0e6 / 0.75;  ///< Y / (1 - nu^2)
  double poisson_ratio = 0.5;
  double yield_stress_pa = 220.0;    ///< sigma0
  double hardening_pa = 1000.0;      ///< K
  double relative_tolerance = 1e-9;  ///< the root search stops at |sigma_v - sigma_y| <= tol * sigma_y
  /// The stress the von Mises check sees: a wrinkled or slack triangle of the
  /// tension field carries no compressive stress and does not yield in compression.
  MembraneModel membrane = MembraneModel::paper;
  double residual_stiffness = 0.0;  ///< of the relaxed membrane (membrane_stress)
};

/// Eq. 4: von Mises stress of a 2x2 membrane stress, sqrt(tr^2 - 3 det) (same unit as `stress`).
[[nodiscard]] double von_mises(const Eigen::Matrix2d& stress);

/// Eq. 5: sigma0 + K ||F_p^T F_p - I||_F (Pa).
[[nodiscard]] double yield_stress_pa(const Eigen::Matrix2d& plastic, const PlasticityParameters& parameters);

/// How a plastic update went.
struct PlasticStep {
  bool yielded = false;          ///< sigma_v > sigma_y before the update
  bool area_preserving = true;   ///< Eq. 6 as printed sufficed (see below)
  double gamma = 0.0;            ///< exponent found in [0, 1] (1: gamma = 1 already met the yield surface)
  int stress_evaluations = 1;    ///< stresses computed (the work of the update; 1 when it did not yield)
  double von_mises_pa = 0.0;     ///< after the update
  double yield_stress_pa = 0.0;  ///< after the update
};

/// Updates `plastic` (F_p) for the total deformation gradient `deformation` (3x2)
/// so that sigma_v = sigma_y when the triangle yields (Eq. 6 with gamma the
/// root of sigma_v - sigma_y in [0, 1], by TOMS 748 on the relaxed membrane and by
/// bisection on the paper's, which keeps the paper's path exactly). Eq. 6 as printed, with
/// det(S)^-1/2, keeps det F_p (area-preserving flow). When even gamma = 1 cannot bring sigma_v down to
/// sigma_y (the elastic area change det S is too far from 1, which the paper assumes does not happen) the
/// update falls back to the same flow without the det factor, F_p <- V S^gamma V^T F_p, whose gamma = 1
/// removes all elastic strain, so a root always exists; `area_preserving` is then false.
PlasticStep update_plastic(const Matrix32d& deformation, Eigen::Matrix2d& plastic,
                           const PlasticityParameters& parameters);

}  // namespace thermoform::sim
