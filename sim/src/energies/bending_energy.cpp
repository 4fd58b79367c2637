#include "energies/bending_energy.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>

namespace thermoform::sim {

Hinges make_hinges(const Triangles& triangles)
{
  // Directed edge (a, b) -> the triangle's third vertex; an interior edge
  // appears once in each direction.
  std::map<std::pair<int, int>, int> opposite;
  for (Eigen::Index t = 0; t < triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      opposite[{triangles(t, k), triangles(t, (k + 1) % 3)}] = triangles(t, (k + 2) % 3);
    }
  }
  std::vector<std::array<int, 4>> list;
  for (const auto& [edge, c] : opposite) {
    const auto [a, b] = edge;
    if (a > b) {
      continue;  // each interior edge once
    }
    const auto other = opposite.find({b, a});
    if (other != opposite.end()) {
      list.push_back({c, a, b, other->second});
    }
  }
  Hinges hinges(static_cast<Eigen::Index>(list.size()), 4);
  for (std::size_t h = 0; h < list.size(); ++h) {
    for (int k = 0; k < 4; ++k) {
      hinges(static_cast<Eigen::Index>(h), k) = list[h][static_cast<std::size_t>(k)];
    }
  }
  return hinges;
}

double hinge_angle(const Eigen::Vector3d& c, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                   const Eigen::Vector3d& d, Vector12d* gradient)
{
  const Eigen::Vector3d e = b - a;
  const Eigen::Vector3d n1 = (a - c).cross(b - c);  // triangle (c, a, b), 2 A_1 long
  const Eigen::Vector3d n2 = (b - d).cross(a - d);  // triangle (d, b, a), 2 A_2 long
  const double e_norm = e.norm();
  const double n1_sq = n1.squaredNorm();
  const double n2_sq = n2.squaredNorm();
  if (!(e_norm > 0.0) || !(n1_sq > 0.0) || !(n2_sq > 0.0)) {
    if (gradient != nullptr) {
      gradient->setZero();
    }
    return 0.0;  // a collapsed hinge has no angle; the membrane keeps it from staying collapsed
  }
  const double angle = std::atan2(n1.cross(n2).dot(e) / e_norm, n1.dot(n2));
  if (gradient != nullptr) {
    const Eigen::Vector3d g1 = n1 / n1_sq;
    const Eigen::Vector3d g2 = n2 / n2_sq;
    // Bridson et al.'s closed form, signed for this angle convention.
    const Eigen::Vector3d dc = -e_norm * g1;
    const Eigen::Vector3d dd = -e_norm * g2;
    const Eigen::Vector3d da = -(c - b).dot(e) / e_norm * g1 - (d - b).dot(e) / e_norm * g2;
    const Eigen::Vector3d db = (c - a).dot(e) / e_norm * g1 + (d - a).dot(e) / e_norm * g2;
    gradient->segment<3>(0) = dc;
    gradient->segment<3>(3) = da;
    gradient->segment<3>(6) = db;
    gradient->segment<3>(9) = dd;
  }
  return angle;
}

BendingEnergy::BendingEnergy(const Hinges& hinges, const SheetMesh& sheet, double stiffness_n_mm)
    : hinges_(hinges), stiffness_n_mm_(stiffness_n_mm)
{
  weight_.resize(static_cast<std::size_t>(hinges.rows()));
  const auto rest = [&](int v) { return Eigen::Vector3d(sheet.rest_mm(v, 0), sheet.rest_mm(v, 1), 0.0); };
  for (Eigen::Index h = 0; h < hinges.rows(); ++h) {
    const Eigen::Vector3d c = rest(hinges(h, 0));
    const Eigen::Vector3d a = rest(hinges(h, 1));
    const Eigen::Vector3d b = rest(hinges(h, 2));
    const Eigen::Vector3d d = rest(hinges(h, 3));
    const double areas = 0.5 * ((a - c).cross(b - c).norm() + (b - d).cross(a - d).norm());
    weight_[static_cast<std::size_t>(h)] = areas > 0.0 ? 3.0 * (b - a).squaredNorm() / areas : 0.0;
  }
}

void BendingEnergy::element(int h, const Positions3& x, Derivatives what, double& value, Vector12d& gradient,
                            Matrix12d& hessian) const
{
  const double w = stiffness_n_mm_ * weight_[static_cast<std::size_t>(h)];
  if (w == 0.0) {
    return;
  }
  const auto p = [&](int k) { return Eigen::Vector3d(x.row(hinges_(h, k)).transpose()); };
  Vector12d dtheta;
  const double theta = hinge_angle(p(0), p(1), p(2), p(3), what == Derivatives::value ? nullptr : &dtheta);
  value += w * theta * theta;
  if (what == Derivatives::value) {
    return;
  }
  gradient += 2.0 * w * theta * dtheta;
  if (what == Derivatives::hessian) {
    hessian += 2.0 * w * dtheta * dtheta.transpose();
  }
}

}  // namespace thermoform::sim
