#pragma once
// The energy terms of the quasi-static sheet problem (polyfem "Form" style):
// every term has a value, a gradient and a Hessian; the Newton solver only sums
// them. Units: positions in mm, forces in N, energies in N mm.

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim {

using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Matrix32d = Eigen::Matrix<double, 3, 2>;

/// How much of an element's derivatives to compute.
enum class Derivatives { value, gradient, hessian };

/// A sum of per-triangle energies. The Hessian is accumulated into 9x9 blocks
/// ordered (corner 0 xyz, corner 1 xyz, corner 2 xyz).
class TriangleEnergy {
 public:
  explicit TriangleEnergy(const Triangles& triangles) : triangles_(triangles) {}
  virtual ~TriangleEnergy() = default;
  TriangleEnergy(const TriangleEnergy&) = delete;
  TriangleEnergy& operator=(const TriangleEnergy&) = delete;

  /// Refresh per-position caches before elements are evaluated at `x` (default: none).
  virtual void prepare(const Positions3& /*x*/) {}
  /// Adds triangle `t`'s value, gradient (if asked) and Hessian (if asked) at
  /// positions `x`. `project_psd` asks for a positive semi-definite Hessian.
  /// Thread-safe for distinct `t`; allocates nothing.
  virtual void element(int t, const Positions3& x, Derivatives what, bool project_psd, double& value,
                       Vector9d& gradient, Matrix9d& hessian) const = 0;

  [[nodiscard]] const Triangles& triangles() const { return triangles_; }

  /// Total energy at `x` (N mm), serial; convenience for tests and tools.
  [[nodiscard]] double value(const Positions3& x);
  /// Gradient at `x`, 3 entries per vertex (N).
  [[nodiscard]] Eigen::VectorXd gradient(const Positions3& x);
  /// Hessian at `x`, 3n x 3n (N/mm), projected per element when `project_psd`.
  [[nodiscard]] Eigen::SparseMatrix<double> hessian(const Positions3& x, bool project_psd = false);

 private:
  const Triangles& triangles_;
};

/// A sum of per-vertex energies (contact, friction).
class VertexEnergy {
 public:
  VertexEnergy() = default;
  virtual ~VertexEnergy() = default;
  VertexEnergy(const VertexEnergy&) = delete;
  VertexEnergy& operator=(const VertexEnergy&) = delete;

  /// Refresh per-position caches (e.g. distance queries) before evaluating at `x`.
  virtual void prepare(const Positions3& /*x*/) {}
  /// Adds vertex `v`'s value, gradient and Hessian (3x3, always PSD).
  /// Thread-safe for distinct `v`; allocates nothing.
  virtual void vertex(int v, const Positions3& x, Derivatives what, double& value, Eigen::Vector3d& gradient,
                      Eigen::Matrix3d& hessian) const = 0;

  /// Total energy at `x` (N mm), serial.
  [[nodiscard]] double value(const Positions3& x);
  /// Gradient at `x`, 3 entries per vertex (N).
  [[nodiscard]] Eigen::VectorXd gradient(const Positions3& x);
  /// Hessian at `x`, block diagonal 3n x 3n (N/mm).
  [[nodiscard]] Eigen::SparseMatrix<double> hessian(const Positions3& x);
};

/// Replaces `hessian` by its nearest positive semi-definite matrix (negative
/// eigenvalues set to zero), by a symmetric eigen-decomposition.
void project_to_psd(Matrix9d& hessian);

}  // namespace thermoform::sim
