#pragma once
// Membrane elasticity, Eq. 1-2 of the paper, on the elastic part F_e = F F_p^-1.

#include <Eigen/Core>
#include <vector>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"
#include "thermoform/sim/simulation_settings.hpp"

#include "energies/energy.hpp"

namespace thermoform::sim {

/// Where a strain state lies in the tension-field model.
enum class MembraneState { taut, wrinkled, slack };

struct TensionField {
  MembraneState state = MembraneState::taut;
  double major_strain = 0.0;                                   ///< g1, the larger principal Green strain
  double minor_strain = 0.0;                                   ///< g2
  Eigen::Vector2d major_direction = Eigen::Vector2d::UnitX();  ///< set when wrinkled
};

/// Classifies the Green strain `green`: slack when g1 <= 0, wrinkled when the
/// minor principal stress g2 + nu g1 of Eq. 2 would be compressive, else taut.
/// The rest state (both strains within 1e-12 of zero) counts as taut.
[[nodiscard]] TensionField tension_field(const Eigen::Matrix2d& green, double poisson_ratio);

/// Eq. 1-2 stress of an elastic deformation gradient `fe` (3x2): the 2x2 tensor
/// stiffness * ((1 - nu) G + nu tr(G) I) with G = (F_e^T F_e - I) / 2. With
/// `stiffness` = Y / (1 - nu^2) in Pa it is the paper's sigma divided by the
/// sheet thickness h, i.e. a stress in Pa comparable with sigma0. With the
/// tension field: Y g1 u1 u1^T when wrinkled, 0 when slack; where it is wrinkled or slack,
/// `residual_stiffness` r (in [0, 1]) keeps r of Eq. 2's stress: (1 - r) S_relaxed + r S_Eq2.
[[nodiscard]] Eigen::Matrix2d membrane_stress(const Matrix32d& fe, double stiffness, double poisson_ratio,
                                              MembraneModel model = MembraneModel::paper,
                                              double residual_stiffness = 0.0);

/// Energy of one triangle (N mm) with current corners `corners` (columns 0..2,
/// mm) and `elastic_map` = Dm^-1 F_p^-1, so that F_e = [x1-x0, x2-x0] elastic_map.
/// The energy is rest_volume * stiffness / 2 * ((1-nu) G:G + nu tr(G)^2): its
/// derivative with respect to G is Eq. 2. `stiffness_n_per_mm2` = Y/(1-nu^2).
/// Writes the gradient / Hessian (added to) when `what` asks for them; the
/// Hessian is projected to PSD when `project_psd`. Allocates nothing. With the
/// tension field the energy is Y/2 g1^2 per unit volume when wrinkled and 0 when
/// slack; its Hessian is PSD everywhere, so it is never projected. With a
/// `residual_stiffness` r in (0, 1] a wrinkled or slack triangle keeps r of Eq. 2's
/// energy: (1 - r) psi_relaxed + r psi_Eq2. With `project_psd` the Eq. 2 share of
/// the Hessian keeps its material part and the geometric part of its tensile
/// stress (PSD by construction); without, it is the exact Hessian.
double membrane_triangle(const Eigen::Matrix3d& corners, const Eigen::Matrix2d& elastic_map,
                         double rest_volume_mm3, double stiffness_n_per_mm2, double poisson_ratio,
                         Derivatives what, bool project_psd, Vector9d& gradient, Matrix9d& hessian,
                         MembraneModel model = MembraneModel::paper, double residual_stiffness = 0.0);

/// The sheet's membrane energy over all triangles.
class MembraneEnergy : public TriangleEnergy {
 public:
  /// Rest shape from the flat `sheet`; stiffness from `material` (Y, nu, h0).
  /// Throws InputError when a rest triangle is degenerate. `residual_stiffness`: see
  /// membrane_triangle (relaxed model only).
  MembraneEnergy(const SheetMesh& sheet, const MaterialProfile& material,
                 MembraneModel model = MembraneModel::paper, double residual_stiffness = 0.0);

  /// Per-triangle plastic deformation gradients F_p (2x2, rest frame); size must match.
  void set_plastic(const std::vector<Eigen::Matrix2d>& plastic);

  void element(int t, const Positions3& x, Derivatives what, bool project_psd, double& value,
               Vector9d& gradient, Matrix9d& hessian) const override;

  /// Dm^-1 of triangle `t` (rest edge matrix inverse, 1/mm).
  [[nodiscard]] const Eigen::Matrix2d& rest_inverse(int t) const { return rest_inverse_[t]; }
  /// Flat rest area of triangle `t` (mm^2).
  [[nodiscard]] double rest_area_mm2(int t) const { return rest_area_mm2_[t]; }
  /// Y / (1 - nu^2) in N/mm^2.
  [[nodiscard]] double stiffness_n_per_mm2() const { return stiffness_n_per_mm2_; }

 private:
  MembraneModel model_;
  double residual_stiffness_;
  std::vector<Eigen::Matrix2d> rest_inverse_;
  std::vector<Eigen::Matrix2d> elastic_map_;
  std::vector<double> rest_area_mm2_;
  double thickness_mm_;
  double stiffness_n_per_mm2_;
  double poisson_ratio_;
};

}  // namespace thermoform::sim
