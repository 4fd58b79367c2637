#include "energies/energy.hpp"

#include <Eigen/Eigenvalues>
#include <vector>

namespace thermoform::sim {

double TriangleEnergy::value(const Positions3& x)
{
  prepare(x);
  double total = 0.0;
  Vector9d g;
  Matrix9d h;
  for (int t = 0; t < static_cast<int>(triangles_.rows()); ++t) {
    element(t, x, Derivatives::value, false, total, g, h);
  }
  return total;
}

Eigen::VectorXd TriangleEnergy::gradient(const Positions3& x)
{
  prepare(x);
  Eigen::VectorXd result = Eigen::VectorXd::Zero(3 * x.rows());
  double value = 0.0;
  Matrix9d h;
  for (int t = 0; t < static_cast<int>(triangles_.rows()); ++t) {
    Vector9d g = Vector9d::Zero();
    element(t, x, Derivatives::gradient, false, value, g, h);
    for (int c = 0; c < 3; ++c) {
      result.segment<3>(3 * triangles_(t, c)) += g.segment<3>(3 * c);
    }
  }
  return result;
}

Eigen::SparseMatrix<double> TriangleEnergy::hessian(const Positions3& x, bool project_psd)
{
  prepare(x);
  std::vector<Eigen::Triplet<double>> triplets;
  double value = 0.0;
  for (int t = 0; t < static_cast<int>(triangles_.rows()); ++t) {
    Vector9d g = Vector9d::Zero();
    Matrix9d h = Matrix9d::Zero();
    element(t, x, Derivatives::hessian, project_psd, value, g, h);
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) {
            triplets.emplace_back(3 * triangles_(t, a) + i, 3 * triangles_(t, b) + j,
                                  h(3 * a + i, 3 * b + j));
          }
        }
      }
    }
  }
  Eigen::SparseMatrix<double> result(3 * x.rows(), 3 * x.rows());
  result.setFromTriplets(triplets.begin(), triplets.end());
  return result;
}

double VertexEnergy::value(const Positions3& x)
{
  prepare(x);
  double total = 0.0;
  Eigen::Vector3d g;
  Eigen::Matrix3d h;
  for (int v = 0; v < static_cast<int>(x.rows()); ++v) {
    vertex(v, x, Derivatives::value, total, g, h);
  }
  return total;
}

Eigen::VectorXd VertexEnergy::gradient(const Positions3& x)
{
  prepare(x);
  Eigen::VectorXd result = Eigen::VectorXd::Zero(3 * x.rows());
  double value = 0.0;
  Eigen::Matrix3d h;
  for (int v = 0; v < static_cast<int>(x.rows()); ++v) {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    vertex(v, x, Derivatives::gradient, value, g, h);
    result.segment<3>(3 * v) = g;
  }
  return result;
}

Eigen::SparseMatrix<double> VertexEnergy::hessian(const Positions3& x)
{
  prepare(x);
  std::vector<Eigen::Triplet<double>> triplets;
  double value = 0.0;
  for (int v = 0; v < static_cast<int>(x.rows()); ++v) {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    vertex(v, x, Derivatives::hessian, value, g, h);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        triplets.emplace_back(3 * v + i, 3 * v + j, h(i, j));
      }
    }
  }
  Eigen::SparseMatrix<double> result(3 * x.rows(), 3 * x.rows());
  result.setFromTriplets(triplets.begin(), triplets.end());
  return result;
}

void project_to_psd(Matrix9d& hessian)
{
  const Eigen::SelfAdjointEigenSolver<Matrix9d> eigen(hessian);
  Vector9d values = eigen.eigenvalues();
  if (values.minCoeff() >= 0.0) {
    return;
  }
  values = values.cwiseMax(0.0);
  hessian = eigen.eigenvectors() * values.asDiagonal() * eigen.eigenvectors().transpose();
}

}  // namespace thermoform::sim
