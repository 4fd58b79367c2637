#include "energies/contact_energy.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace thermoform::sim {

double contact_vertex(double distance_mm, const Eigen::Vector3d& normal, double half_thickness_mm,
                      double stiffness_n_per_mm, Derivatives what, Eigen::Vector3d& gradient,
                      Eigen::Matrix3d& hessian)
{
  const double gap = half_thickness_mm - distance_mm;
  if (gap <= 0.0) {
    return 0.0;
  }
  if (what != Derivatives::value) {
    gradient -= stiffness_n_per_mm * gap * normal;
    if (what == Derivatives::hessian) {
      hessian += stiffness_n_per_mm * normal * normal.transpose();
    }
  }
  return 0.5 * stiffness_n_per_mm * gap * gap;
}

ContactEnergy::ContactEnergy(DistanceCache& cache, double repulsion_n_per_mm3, double half_thickness_mm,
                             int vertex_count)
    : cache_(cache),
      repulsion_n_per_mm3_(repulsion_n_per_mm3),
      half_thickness_mm_(half_thickness_mm),
      active_(static_cast<std::size_t>(vertex_count), 1),
      lumped_area_mm2_(Eigen::VectorXd::Ones(vertex_count))
{
}

void ContactEnergy::prepare(const Positions3& x)
{
  cache_.update(x, active_, half_thickness_mm_);
}

void ContactEnergy::vertex(int v, const Positions3& x, Derivatives what, double& value,
                           Eigen::Vector3d& gradient, Eigen::Matrix3d& hessian) const
{
  if (active_[v] == 0) {
    return;
  }
  const Eigen::Vector3d p = x.row(v).transpose();
  if (!cache_.exact_at(v, p)) {
    return;  // prepare() proved it farther than h0/2
  }
  const SurfaceSample& s = cache_.sample(v);
  value += contact_vertex(s.signed_distance_mm, s.normal, half_thickness_mm_,
                          repulsion_n_per_mm3_ * lumped_area_mm2_[v], what, gradient, hessian);
}

double ContactEnergy::normal_force_n(int v, const Eigen::Vector3d& x) const
{
  if (active_[v] == 0 || !cache_.exact_at(v, x)) {
    return 0.0;
  }
  const double gap = half_thickness_mm_ - cache_.sample(v).signed_distance_mm;
  return gap > 0.0 ? repulsion_n_per_mm3_ * lumped_area_mm2_[v] * gap : 0.0;
}

FrictionEnergy::FrictionEnergy(double friction_coefficient, double smoothing_mm, int vertex_count)
    : friction_coefficient_(friction_coefficient),
      smoothing_mm_(smoothing_mm),
      normal_force_n_(static_cast<std::size_t>(vertex_count), 0.0),
      tangent_(static_cast<std::size_t>(vertex_count), Matrix32d::Zero()),
      start_mm_(static_cast<std::size_t>(vertex_count), Eigen::Vector3d::Zero())
{
}

void FrictionEnergy::set_lagged(int v, double normal_force_n, const Eigen::Vector3d& normal,
                                const Eigen::Vector3d& start_mm)
{
  normal_force_n_[v] = normal_force_n;
  start_mm_[v] = start_mm;
  // Any orthonormal basis of the tangent plane: the potential depends on |u| only.
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d helper = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d t0 = n.cross(helper).normalized();
  tangent_[v].col(0) = t0;
  tangent_[v].col(1) = n.cross(t0);
}

void FrictionEnergy::clear()
{
  std::fill(normal_force_n_.begin(), normal_force_n_.end(), 0.0);
}

void FrictionEnergy::vertex(int v, const Positions3& x, Derivatives what, double& value,
                            Eigen::Vector3d& gradient, Eigen::Matrix3d& hessian) const
{
  const double lambda = normal_force_n_[v];
  if (lambda <= 0.0) {
    return;
  }
  const double scale = friction_coefficient_ * lambda;
  const double eps = smoothing_mm_;
  const Matrix32d& t = tangent_[v];
  const Eigen::Vector2d u = t.transpose() * (x.row(v).transpose() - start_mm_[v]);
  const double y = u.norm();
  // IPC's f0: C1 blend of y^2/eps ... and |y| at eps, f1 = f0'.
  double f0 = 0.0;
  double f1_over_y = 0.0;
  if (y < eps) {
    f0 = -y * y * y / (3.0 * eps * eps) + y * y / eps + eps / 3.0;
    f1_over_y = 2.0 / eps - y / (eps * eps);
  } else {
    f0 = y;
    f1_over_y = 1.0 / y;
  }
  value += scale * f0;
  if (what == Derivatives::value) {
    return;
  }
  gradient += scale * f1_over_y * (t * u);
  if (what != Derivatives::hessian) {
    return;
  }
  Eigen::Matrix2d local;
  if (y < eps) {
    // f1/y I - u u^T / (y eps^2): PSD for y < eps (eigenvalues 2/eps - 2y/eps^2 and 2/eps - y/eps^2).
    local = f1_over_y * Eigen::Matrix2d::Identity();
    if (y > 0.0) {
      local -= u * u.transpose() / (y * eps * eps);
    }
  } else {
    local = (Eigen::Matrix2d::Identity() - u * u.transpose() / (y * y)) / y;
  }
  hessian += scale * t * local * t.transpose();
}

}  // namespace thermoform::sim
