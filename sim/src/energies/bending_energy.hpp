#pragma once
// A small bending stiffness across the sheet's interior edges (discrete-shell
// hinges, Grinspun et al. 2003, flat rest state). The paper's membrane has
// none; without it a sheet pressed into hoop compression can wrinkle at the
// mesh scale, and which way it wrinkles is decided by round-off (docs/sim.md).

#include <Eigen/Core>
#include <vector>

#include "energies/energy.hpp"

namespace thermoform::sim {

using Vector12d = Eigen::Matrix<double, 12, 1>;
using Matrix12d = Eigen::Matrix<double, 12, 12>;

/// Two triangles sharing an interior edge: vertices (c, a, b, d), with a-b the
/// shared edge, c opposite it in the triangle (c, a, b) and d in (d, b, a).
using Hinges = Eigen::Matrix<int, Eigen::Dynamic, 4, Eigen::RowMajor>;

/// The interior edges of a consistently oriented triangle mesh.
[[nodiscard]] Hinges make_hinges(const Triangles& triangles);

/// Signed dihedral angle of the hinge (rad): 0 when flat, positive when the
/// hinge folds towards the normal of (c, a, b). Gradient by the closed form
/// of Bridson et al. 2003.
double hinge_angle(const Eigen::Vector3d& c, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                   const Eigen::Vector3d& d, Vector12d* gradient);

/// E = sum over hinges of stiffness * 3 |e|^2 / (A_1 + A_2) * theta^2 (rest
/// edge length and areas), stiffness in N mm. The Hessian is the Gauss-Newton
/// 2 w grad(theta) grad(theta)^T: always PSD, exact where the sheet is flat.
class BendingEnergy {
 public:
  BendingEnergy(const Hinges& hinges, const SheetMesh& sheet, double stiffness_n_mm);

  [[nodiscard]] const Hinges& hinges() const { return hinges_; }
  [[nodiscard]] double stiffness_n_mm() const { return stiffness_n_mm_; }
  /// Adds hinge `h`'s value, gradient and Hessian (ordered c, a, b, d; xyz each).
  /// Thread-safe for distinct `h`.
  void element(int h, const Positions3& x, Derivatives what, double& value, Vector12d& gradient,
               Matrix12d& hessian) const;

 private:
  const Hinges& hinges_;
  std::vector<double> weight_;  // 3 |e|^2 / (A_1 + A_2) per hinge, rest state
  double stiffness_n_mm_;
};

}  // namespace thermoform::sim
