#include "energies/pressure_energy.hpp"

#include <Eigen/Dense>

namespace thermoform::sim {

namespace {

Eigen::Matrix3d cross_matrix(const Eigen::Vector3d& v)
{
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

}  // namespace

double pressure_triangle(const Eigen::Matrix3d& corners, double pressure_n_per_mm2, Derivatives what,
                         Vector9d& gradient, Matrix9d& hessian)
{
  const double p = pressure_n_per_mm2;
  const double value = p * corners.col(0).dot(corners.col(1).cross(corners.col(2))) / 6.0;
  if (what == Derivatives::value) {
    return value;
  }
  // dV/dx_i = x_j x x_k / 6 for (i, j, k) cyclic.
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    const int k = (i + 2) % 3;
    gradient.segment<3>(3 * i) += p / 6.0 * corners.col(j).cross(corners.col(k));
  }
  if (what == Derivatives::gradient) {
    return value;
  }
  // d(x_j x x_k)/dx_k = [x_j]x and d(x_j x x_k)/dx_j = -[x_k]x.
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    const int k = (i + 2) % 3;
    hessian.block<3, 3>(3 * i, 3 * j) += -p / 6.0 * cross_matrix(corners.col(k));
    hessian.block<3, 3>(3 * i, 3 * k) += p / 6.0 * cross_matrix(corners.col(j));
  }
  return value;
}

void PressureEnergy::element(int t, const Positions3& x, Derivatives what, bool /*project_psd*/,
                             double& value, Vector9d& gradient, Matrix9d& hessian) const
{
  if (pressure_n_per_mm2_ == 0.0) {
    return;
  }
  const auto tri = triangles().row(t);
  Eigen::Matrix3d corners;
  for (int c = 0; c < 3; ++c) {
    corners.col(c) = x.row(tri(c)).transpose() - reference_mm_;
  }
  value += pressure_triangle(corners, pressure_n_per_mm2_, what, gradient, hessian);
}

}  // namespace thermoform::sim
