#include "energies/membrane_energy.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>

#include "thermoform/sim/errors.hpp"

namespace thermoform::sim {

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// d vec(F_e) / d x_m = a(m, j) I3 for column j of F_e: the rest map is linear.
Eigen::Matrix<double, 3, 2> corner_weights(const Eigen::Matrix2d& elastic_map)
{
  Eigen::Matrix<double, 3, 2> a;
  a.row(0) = -(elastic_map.row(0) + elastic_map.row(1));
  a.row(1) = elastic_map.row(0);
  a.row(2) = elastic_map.row(1);
  return a;
}

// scale (W x I3) M (W x I3)^T for N x 2 weights W and a 6x6 M in 3x3 blocks:
// block (m, n) is scale sum_jl W(m, j) W(n, l) M_jl.
template <int N>
Eigen::Matrix<double, 3 * N, 3 * N> weighted_blocks(const Eigen::Matrix<double, N, 2>& w, const Matrix6d& m,
                                                    double scale)
{
  Eigen::Matrix<double, 3 * N, 3 * N> out;
  for (int i = 0; i < N; ++i) {
    for (int k = 0; k < N; ++k) {
      Eigen::Matrix3d block = Eigen::Matrix3d::Zero();
      for (int j = 0; j < 2; ++j) {
        for (int l = 0; l < 2; ++l) {
          block += w(i, j) * w(k, l) * m.block<3, 3>(3 * j, 3 * l);
        }
      }
      out.template block<3, 3>(3 * i, 3 * k) = scale * block;
    }
  }
  return out;
}

// The 9x9 Hessian is V (A x I3) dpsi (A x I3)^T with A = corner_weights (3x2).
// With the thin QR A = Q R it equals (Q x I3) M (Q x I3)^T, M = V (R x I3)
// dpsi (R x I3)^T (6x6), and Q x I3 has orthonormal columns: the nonzero
// eigenpairs of the Hessian are those of M, the other three (rigid
// translations) are zero. So the PSD projection of the Hessian is (Q x I3)
// proj(M) (Q x I3)^T, the same matrix as projecting the 9x9 directly, for a
// 6x6 eigen-decomposition (about a third of the cost). Leaves `local`
// unchanged when M is already PSD.
void project_through_corner_weights(const Eigen::Matrix<double, 3, 2>& a, const Matrix6d& dpsi,
                                    double rest_volume_mm3, Matrix9d& local)
{
  // Gram-Schmidt: the columns of A are independent (the elastic map is invertible).
  const double r00 = a.col(0).norm();
  const Eigen::Vector3d q0 = a.col(0) / r00;
  const double r01 = q0.dot(a.col(1));
  const Eigen::Vector3d w = a.col(1) - r01 * q0;
  const double r11 = w.norm();
  Eigen::Matrix<double, 3, 2> q;
  q.col(0) = q0;
  q.col(1) = w / r11;
  Eigen::Matrix2d r;
  r << r00, r01, 0.0, r11;
  const Matrix6d m = weighted_blocks<2>(r, dpsi, rest_volume_mm3);
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(m);
  Eigen::Matrix<double, 6, 1> values = eigen.eigenvalues();
  if (values.minCoeff() >= 0.0) {
    return;
  }
  values = values.cwiseMax(0.0);
  const Matrix6d projected = eigen.eigenvectors() * values.asDiagonal() * eigen.eigenvectors().transpose();
  local = weighted_blocks<3>(q, projected, 1.0);
}

// Eq. 2's stress c((1-nu) G + nu tr(G) I) where taut; with the tension field
// Y g1 u1 u1^T (Y = c (1 - nu^2)) where wrinkled and 0 where slack.
Eigen::Matrix2d stress_in_state(const Eigen::Matrix2d& green, const TensionField& field, double c, double nu)
{
  switch (field.state) {
    case MembraneState::slack:
      return Eigen::Matrix2d::Zero();
    case MembraneState::wrinkled:
      // Uniaxial tension along the major direction; the wrinkles take up the rest.
      return c * (1.0 - nu * nu) * field.major_strain * field.major_direction *
             field.major_direction.transpose();
    case MembraneState::taut:
      break;
  }
  return c * ((1.0 - nu) * green + nu * green.trace() * Eigen::Matrix2d::Identity());
}

// V d^2 psi / dx_m dx_n of the relaxed membrane in closed form, one 3x3 block
// per corner pair, with f_m = F a_m (a_m: row m of the corner weights):
//   geometric part  (a_m . S a_n) I,
//   taut            c (1 - nu) / 2 ((a_m . a_n) F F^T + f_n f_m^T) + c nu f_m f_n^T,
//   wrinkled        Y (p_m p_n^T + 2 g1 / (g1 - g2) q_m q_n^T), with
//                   p_m = (a_m . u1) F u1, q_m = ((a_m . u2) F u1 + (a_m . u1) F u2) / 2.
// These are the bilinear forms dG_m : dS(dG_n) of the comment in
// membrane_triangle with dG_m = sym(F^T dx_m a_m^T): the same matrix as the
// assembly through d^2 psi / dF^2 to round-off, for about a third of its time.
// Adds entry(m, n, i, j), plus the geometric part on the diagonal, at (3m + i, 3n + j) for every
// block m <= n and at its mirror. Scalar sums keep every term in registers (3x3 temporaries went
// through the stack); the loops are unrolled by hand, as GCC does not for the mirror branch.
template <class Entry>
void add_blocks(const Eigen::Matrix3d& geometric, Matrix9d& hessian, const Entry& entry)
{
  for (int m = 0; m < 3; ++m) {
    for (int n = m; n < 3; ++n) {
#pragma GCC unroll 3
      for (int j = 0; j < 3; ++j) {
#pragma GCC unroll 3
        for (int i = 0; i < 3; ++i) {
          const double value = entry(m, n, i, j) + (i == j ? geometric(m, n) : 0.0);
          hessian(3 * m + i, 3 * n + j) += value;
          if (n != m) {
            hessian(3 * n + j, 3 * m + i) += value;
          }
        }
      }
    }
  }
}

// The principal values major >= minor of a symmetric 2 x 2 tensor.
struct PrincipalValues {
  double major;
  double minor;
};

PrincipalValues principal_values(const Eigen::Matrix2d& m)
{
  const double mean = 0.5 * (m(0, 0) + m(1, 1));
  // sqrt, not std::hypot: strains are far from overflow, and hypot's care cost 4 % of a calibration run.
  const double half_difference = 0.5 * (m(0, 0) - m(1, 1));
  const double half_gap = std::sqrt(half_difference * half_difference + m(0, 1) * m(0, 1));
  return {mean + half_gap, mean - half_gap};
}

// The unit eigenvector of `major`, from whichever row of M - major I is better conditioned.
Eigen::Vector2d major_direction(const Eigen::Matrix2d& m, double major)
{
  const Eigen::Vector2d a(m(0, 1), major - m(0, 0));
  const Eigen::Vector2d b(major - m(1, 1), m(0, 1));
  return (a.squaredNorm() >= b.squaredNorm() ? a : b).normalized();
}

// The tensile part of a symmetric 2 x 2 stress: its negative principal stresses set to 0.
Eigen::Matrix2d tensile_part(const Eigen::Matrix2d& stress)
{
  const PrincipalValues p = principal_values(stress);
  if (p.major <= 0.0) {
    return Eigen::Matrix2d::Zero();
  }
  if (p.minor >= 0.0) {
    return stress;
  }
  const Eigen::Vector2d u = major_direction(stress, p.major);
  return p.major * u * u.transpose();
}

void add_relaxed_hessian(const Matrix32d& fe, const Eigen::Matrix<double, 3, 2>& a,
                         const Eigen::Matrix2d& stress, const TensionField& field, double c, double nu,
                         double rest_volume_mm3, Matrix9d& hessian)
{
  const double v = rest_volume_mm3;
  const Eigen::Matrix3d geometric = v * (a * stress * a.transpose());
  if (field.state == MembraneState::wrinkled) {
    const double uniaxial = v * c * (1.0 - nu * nu);
    const double rotation = 2.0 * uniaxial * field.major_strain / (field.major_strain - field.minor_strain);
    const Eigen::Vector2d& u1 = field.major_direction;
    const Eigen::Vector2d u2(-u1.y(), u1.x());
    const Eigen::Vector3d fu1 = fe * u1;
    const Eigen::Vector3d fu2 = fe * u2;
    const Eigen::Vector3d along = a * u1;
    const Eigen::Vector3d across = a * u2;
    Eigen::Matrix3d p;
    Eigen::Matrix3d q;
    for (int m = 0; m < 3; ++m) {
      p.col(m) = along[m] * fu1;
      q.col(m) = 0.5 * (across[m] * fu1 + along[m] * fu2);
    }
    add_blocks(geometric, hessian, [&](int m, int n, int i, int j) {
      return uniaxial * p(i, m) * p(j, n) + rotation * q(i, m) * q(j, n);
    });
    return;
  }
  const Eigen::Matrix3d f = fe * a.transpose();  // column m: F a_m
  const Eigen::Matrix3d metric = fe * fe.transpose();
  const Eigen::Matrix3d gram = a * a.transpose();
  const double shear = 0.5 * v * c * (1.0 - nu);
  const double dilation = v * c * nu;
  add_blocks(geometric, hessian, [&](int m, int n, int i, int j) {
    return shear * (gram(m, n) * metric(i, j) + f(i, n) * f(j, m)) + dilation * f(i, m) * f(j, n);
  });
}

}  // namespace

TensionField tension_field(const Eigen::Matrix2d& green, double poisson_ratio)
{
  TensionField f;
  // Principal Green strains g1 >= g2 of the symmetric 2x2 G.
  const PrincipalValues g = principal_values(green);
  f.major_strain = g.major;
  f.minor_strain = g.minor;
  // The rest state is the relaxed energy's kink. There, and within round-off
  // of it, take the taut side: an unstrained sheet (the flat sheet at first
  // contact) then has Eq. 2's stiffness instead of none, and Newton no
  // longer has to shift its way out of an all-slack Hessian.
  constexpr double rest_strain = 1e-12;
  if (std::max(std::abs(f.major_strain), std::abs(f.minor_strain)) <= rest_strain) {
    return f;
  }
  if (f.major_strain <= 0.0) {
    f.state = MembraneState::slack;
    return f;
  }
  if (f.minor_strain + poisson_ratio * f.major_strain >= 0.0) {
    f.state = MembraneState::taut;
    return f;
  }
  f.state = MembraneState::wrinkled;
  f.major_direction = major_direction(green, f.major_strain);
  return f;
}

Eigen::Matrix2d membrane_stress(const Matrix32d& fe, double stiffness, double poisson_ratio,
                                MembraneModel model, double residual_stiffness)
{
  const Eigen::Matrix2d green = 0.5 * (fe.transpose() * fe - Eigen::Matrix2d::Identity());
  const TensionField field =
      model == MembraneModel::relaxed ? tension_field(green, poisson_ratio) : TensionField{};
  const Eigen::Matrix2d stress = stress_in_state(green, field, stiffness, poisson_ratio);
  if (field.state == MembraneState::taut || residual_stiffness <= 0.0) {
    return stress;
  }
  return (1.0 - residual_stiffness) * stress +
         residual_stiffness * stress_in_state(green, TensionField{}, stiffness, poisson_ratio);
}

namespace {

// Eq. 2's Hessian through d^2 psi / dF^2, times `scale`, added to `hessian`; projected to PSD when
// asked and the stress is not PSD. Column by column: dP = dF S + F dS(dG(dF)), dS linear in dG.
void add_paper_hessian(const Matrix32d& fe, const Eigen::Matrix<double, 3, 2>& a,
                       const Eigen::Matrix2d& stress, double c, double nu, double rest_volume_mm3,
                       bool project_psd, double scale, Matrix9d& hessian)
{
  Matrix6d dpsi;
  for (int j = 0; j < 2; ++j) {
    for (int r = 0; r < 3; ++r) {
      Eigen::Matrix2d d_green = Eigen::Matrix2d::Zero();
      d_green.row(j) += 0.5 * fe.row(r);
      d_green.col(j) += 0.5 * fe.row(r).transpose();
      const Eigen::Matrix2d d_stress = stress_in_state(d_green, TensionField{}, c, nu);
      Matrix32d d_piola = fe * d_stress;
      d_piola.row(r) += stress.row(j);
      dpsi.col(3 * j + r) = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(d_piola.data());
    }
  }
  Matrix9d local = weighted_blocks<3>(a, dpsi, rest_volume_mm3);
  // A PSD stress makes the exact Hessian its own projection: the
  // eigen-decomposition is skipped.
  const bool stress_psd = stress.trace() >= 0.0 && stress.determinant() >= 0.0;
  if (project_psd && !stress_psd) {
    project_through_corner_weights(a, dpsi, rest_volume_mm3, local);
  }
  if (scale == 1.0) {
    hessian += local;
  } else {
    hessian += scale * local;
  }
}

}  // namespace

double membrane_triangle(const Eigen::Matrix3d& corners, const Eigen::Matrix2d& elastic_map,
                         double rest_volume_mm3, double stiffness_n_per_mm2, double poisson_ratio,
                         Derivatives what, bool project_psd, Vector9d& gradient, Matrix9d& hessian,
                         MembraneModel model, double residual_stiffness)
{
  Matrix32d edges;
  edges.col(0) = corners.col(1) - corners.col(0);
  edges.col(1) = corners.col(2) - corners.col(0);
  const Matrix32d fe = edges * elastic_map;
  const double c = stiffness_n_per_mm2;
  const double nu = poisson_ratio;
  const Eigen::Matrix2d green = 0.5 * (fe.transpose() * fe - Eigen::Matrix2d::Identity());
  TensionField field;  // taut unless the tension-field model says otherwise
  if (model == MembraneModel::relaxed) {
    field = tension_field(green, nu);
  }
  // Where the tension field relaxes Eq. 2 (wrinkled or slack), the residual stiffness keeps a share
  // of it: psi = (1 - r) psi_relaxed + r psi_Eq2, the same where taut.
  const double residual = field.state != MembraneState::taut ? residual_stiffness : 0.0;
  if (field.state == MembraneState::slack && residual == 0.0) {
    return 0.0;  // no stress, no stiffness: the sheet is loose
  }
  const Eigen::Matrix2d relaxed_stress = stress_in_state(green, field, c, nu);
  const Eigen::Matrix2d paper_stress =
      residual > 0.0 ? stress_in_state(green, TensionField{}, c, nu) : Eigen::Matrix2d::Zero();
  // S : G / 2 per unit volume; wrinkled: S : G = Y g1 (u1.G.u1) = Y g1^2, the uniaxial energy.
  const auto energy_of = [&](const Eigen::Matrix2d& stress) {
    return rest_volume_mm3 * 0.5 * (stress.array() * green.array()).sum();
  };
  const Eigen::Matrix2d stress =
      residual > 0.0 ? ((1.0 - residual) * relaxed_stress + residual * paper_stress).eval() : relaxed_stress;
  const double value = residual > 0.0
                           ? (1.0 - residual) * energy_of(relaxed_stress) + residual * energy_of(paper_stress)
                           : energy_of(relaxed_stress);
  if (what == Derivatives::value) {
    return value;
  }
  const Eigen::Matrix<double, 3, 2> a = corner_weights(elastic_map);
  const Matrix32d piola = fe * stress;
  for (int m = 0; m < 3; ++m) {
    gradient.segment<3>(3 * m) += rest_volume_mm3 * (a(m, 0) * piola.col(0) + a(m, 1) * piola.col(1));
  }
  if (what == Derivatives::gradient) {
    return value;
  }
  if (model == MembraneModel::paper) {
    // Eq. 2 keeps its general assembly through d^2 psi / dF^2: --membrane paper
    // reproduces the published figures, which depend on this round-off.
    add_paper_hessian(fe, a, stress, c, nu, rest_volume_mm3, project_psd, 1.0, hessian);
    return value;
  }
  // The material part dG : dS(dG) is PSD (taut: c((1-nu) dG:dG + nu tr(dG)^2);
  // wrinkled: Y((u1.dG.u1)^2 + 2 g1/(g1-g2) (u1.dG.u2)^2), where wrinkled
  // dS = Y((u1.dG.u1) u1 u1^T + (u1.dG.u2) g1 / (g1 - g2) (u1 u2^T + u2 u1^T)),
  // g1 - g2 > (1 + nu) g1 > 0), and the geometric part dF S dF^T is PSD when S
  // is. The tension field never has a compressive S, so its Hessian is PSD as
  // it is and never projected. Its residual share is Eq. 2's, whose stress is
  // compressive there: made PSD below.
  if (residual == 0.0) {
    add_relaxed_hessian(fe, a, relaxed_stress, field, c, nu, rest_volume_mm3, hessian);
    return value;
  }
  if (field.state == MembraneState::wrinkled) {
    Matrix9d relaxed_part = Matrix9d::Zero();
    add_relaxed_hessian(fe, a, relaxed_stress, field, c, nu, rest_volume_mm3, relaxed_part);
    hessian += (1.0 - residual) * relaxed_part;
  }
  if (!project_psd) {
    add_paper_hessian(fe, a, paper_stress, c, nu, rest_volume_mm3, false, residual, hessian);
    return value;
  }
  // Projected: Eq. 2's material part, which is PSD, and its geometric part with the stress's tensile
  // part only, PSD by construction. The exact projection's 6 x 6 eigen-decomposition in every wrinkled
  // and slack triangle cost a fifth of the 10k forming.
  Matrix9d residual_part = Matrix9d::Zero();
  add_relaxed_hessian(fe, a, tensile_part(paper_stress), TensionField{}, c, nu, rest_volume_mm3,
                      residual_part);
  hessian += residual * residual_part;
  return value;
}

MembraneEnergy::MembraneEnergy(const SheetMesh& sheet, const MaterialProfile& material, MembraneModel model,
                               double residual_stiffness)
    : TriangleEnergy(sheet.triangles),
      model_(model),
      residual_stiffness_(residual_stiffness),
      thickness_mm_(material.thickness_mm),
      stiffness_n_per_mm2_(material.youngs_modulus_pa * 1e-6 /
                           (1.0 - material.poisson_ratio * material.poisson_ratio)),
      poisson_ratio_(material.poisson_ratio)
{
  const auto count = static_cast<std::size_t>(sheet.triangles.rows());
  rest_inverse_.resize(count);
  rest_area_mm2_.resize(count);
  for (std::size_t t = 0; t < count; ++t) {
    const auto tri = sheet.triangles.row(static_cast<Eigen::Index>(t));
    Eigen::Matrix2d dm;
    dm.col(0) = (sheet.rest_mm.row(tri(1)) - sheet.rest_mm.row(tri(0))).transpose();
    dm.col(1) = (sheet.rest_mm.row(tri(2)) - sheet.rest_mm.row(tri(0))).transpose();
    const double det = dm.determinant();
    if (!(det > 0.0)) {
      throw InputError("sheet mesh: triangle " + std::to_string(t) + " is degenerate or clockwise");
    }
    rest_inverse_[t] = dm.inverse();
    rest_area_mm2_[t] = 0.5 * det;
  }
  elastic_map_ = rest_inverse_;
}

void MembraneEnergy::set_plastic(const std::vector<Eigen::Matrix2d>& plastic)
{
  for (std::size_t t = 0; t < elastic_map_.size(); ++t) {
    elastic_map_[t] = rest_inverse_[t] * plastic[t].inverse();
  }
}

void MembraneEnergy::element(int t, const Positions3& x, Derivatives what, bool project_psd, double& value,
                             Vector9d& gradient, Matrix9d& hessian) const
{
  const auto tri = triangles().row(t);
  Eigen::Matrix3d corners;
  for (int c = 0; c < 3; ++c) {
    corners.col(c) = x.row(tri(c)).transpose();
  }
  // The elastic energy per unit volume is measured on the rest volume A0 h0:
  // plastic flow conserves volume, so this is also the volume of the plastically
  // deformed intermediate shape.
  value +=
      membrane_triangle(corners, elastic_map_[t], rest_area_mm2_[t] * thickness_mm_, stiffness_n_per_mm2_,
                        poisson_ratio_, what, project_psd, gradient, hessian, model_, residual_stiffness_);
}

}  // namespace thermoform::sim
