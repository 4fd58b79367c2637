#pragma once
// Air pressure, Eq. 10, as the derivative of a potential: p times the signed
// volume under the sheet, so that its Hessian is symmetric.

#include "energies/energy.hpp"

namespace thermoform::sim {

/// Signed-volume contribution of one triangle (mm^3, relative to the origin)
/// x0 . (x1 x x2) / 6, and its derivatives scaled by `pressure_n_per_mm2`
/// (added to `gradient` / `hessian`). Its gradient at a corner summed over the
/// one-ring of an interior vertex is A n / 3 per triangle: Eq. 10's force with
/// the sign flipped. The Hessian is exact, symmetric and indefinite.
double pressure_triangle(const Eigen::Matrix3d& corners, double pressure_n_per_mm2, Derivatives what,
                         Vector9d& gradient, Matrix9d& hessian);

/// E = p V(x): moving the sheet down (against its upward normal) releases
/// energy, so the force -dE/dx is -p A n / 3 per corner, as in Eq. 10.
/// The Hessian is never projected (projection per element would depend on the
/// origin); the solver regularises when the sum is not positive definite.
class PressureEnergy : public TriangleEnergy {
 public:
  explicit PressureEnergy(const Triangles& triangles) : TriangleEnergy(triangles) {}

  /// Pressure difference across the sheet in Pa (>= 0 pushes down).
  void set_pressure_pa(double pressure_pa) { pressure_n_per_mm2_ = pressure_pa * 1e-6; }
  [[nodiscard]] double pressure_pa() const { return pressure_n_per_mm2_ * 1e6; }
  /// The volume is measured relative to `reference_mm` (default the origin):
  /// interior forces do not depend on it; a point near the sheet keeps the
  /// energy small, which keeps the line search's energy comparisons accurate.
  void set_reference(const Eigen::Vector3d& reference_mm) { reference_mm_ = reference_mm; }

  void element(int t, const Positions3& x, Derivatives what, bool project_psd, double& value,
               Vector9d& gradient, Matrix9d& hessian) const override;

 private:
  double pressure_n_per_mm2_ = 0.0;
  Eigen::Vector3d reference_mm_ = Eigen::Vector3d::Zero();
};

}  // namespace thermoform::sim
