#pragma once
// Repulsion from the mold, Eq. 8, as the potential 0.5 k_r M (h0/2 - d)^2.

#include <Eigen/Core>
#include <vector>

#include "distance/distance_cache.hpp"
#include "energies/energy.hpp"

namespace thermoform::sim {

/// Contact potential of one vertex at signed distance `distance_mm` with unit
/// normal `normal`: 0.5 k M (h0/2 - d)^2 for d < h0/2, else 0, with
/// `stiffness_n_per_mm` = k_r M. Its force is Eq. 8. The Hessian is k M n n^T
/// (exact where the nearest feature is a face, the Gauss-Newton part near
/// edges and vertices; always PSD). Values are added to the outputs.
double contact_vertex(double distance_mm, const Eigen::Vector3d& normal, double half_thickness_mm,
                      double stiffness_n_per_mm, Derivatives what, Eigen::Vector3d& gradient,
                      Eigen::Matrix3d& hessian);

class ContactEnergy : public VertexEnergy {
 public:
  /// `repulsion_n_per_mm3` = k_r, `half_thickness_mm` = h0/2. Samples come from `cache`.
  ContactEnergy(DistanceCache& cache, double repulsion_n_per_mm3, double half_thickness_mm, int vertex_count);

  /// Which vertices take part (0 for clamped or attached vertices).
  void set_active(const std::vector<char>& active) { active_ = active; }
  /// M per vertex: a third of the one-ring area (mm^2), lagged per step.
  void set_lumped_area(const Eigen::VectorXd& area_mm2) { lumped_area_mm2_ = area_mm2; }

  void prepare(const Positions3& x) override;
  void vertex(int v, const Positions3& x, Derivatives what, double& value, Eigen::Vector3d& gradient,
              Eigen::Matrix3d& hessian) const override;

  /// The magnitude of Eq. 8's force at `x` for vertex `v` (N), 0 out of contact.
  /// Valid after prepare(x).
  [[nodiscard]] double normal_force_n(int v, const Eigen::Vector3d& x) const;
  [[nodiscard]] double half_thickness_mm() const { return half_thickness_mm_; }

 private:
  DistanceCache& cache_;
  double repulsion_n_per_mm3_;
  double half_thickness_mm_;
  std::vector<char> active_;
  Eigen::VectorXd lumped_area_mm2_;
};

/// Lagged, smoothed Coulomb friction (Eq. 9) during loading, as in IPC: per
/// step the normal force lambda, the tangent plane T and the start position
/// are frozen; the potential mu lambda f0(|T^T (x - x_start)|) with f0 the C1
/// smoothing of |u| below `smoothing_mm` gives the friction force -mu lambda u/|u|
/// once sliding and a stiff spring 2 mu lambda / eps while sticking.
class FrictionEnergy : public VertexEnergy {
 public:
  FrictionEnergy(double friction_coefficient, double smoothing_mm, int vertex_count);

  /// Freezes the state of vertex `v` for this step: normal force (N, 0: no
  /// friction), contact normal and start position.
  void set_lagged(int v, double normal_force_n, const Eigen::Vector3d& normal,
                  const Eigen::Vector3d& start_mm);
  /// Removes every vertex's lagged state.
  void clear();

  void vertex(int v, const Positions3& x, Derivatives what, double& value, Eigen::Vector3d& gradient,
              Eigen::Matrix3d& hessian) const override;

 private:
  double friction_coefficient_;
  double smoothing_mm_;
  std::vector<double> normal_force_n_;
  std::vector<Matrix32d> tangent_;
  std::vector<Eigen::Vector3d> start_mm_;
};

}  // namespace thermoform::sim
