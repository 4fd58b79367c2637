#pragma once
// Central finite differences for derivative checks (ipc-toolkit's compare_gradient idea).

#include <Eigen/Core>
#include <functional>

namespace thermoform::sim::testing {

/// Central-difference gradient of `f` at `x` with step `h`.
Eigen::VectorXd fd_gradient(const std::function<double(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x,
                            double h);
/// Central-difference Jacobian of `g` at `x` with step `h` (columns = d g / d x_j).
Eigen::MatrixXd fd_jacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& g,
                            const Eigen::VectorXd& x, double h);
/// max |a - b| / max(scale, max |b|).
double relative_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double scale = 1e-12);

}  // namespace thermoform::sim::testing
