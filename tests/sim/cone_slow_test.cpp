// The paper's truncated cone (Sec. 7.1) on the default machine and material,
// through the real mold distance: attachment, symmetry, thickness, mesh convergence.
#include <Eigen/Dense>
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "thermoform/sim/bench.hpp"
#include "thermoform/sim/mold_distance.hpp"
#include "thermoform/sim/mold_shapes.hpp"
#include "thermoform/sim/profile_loader.hpp"
#include "thermoform/sim/sheet_mesher.hpp"
#include "thermoform/sim/simulation.hpp"

namespace thermoform::sim {
namespace {

constexpr double kHeight = 30.0;
constexpr double kTop = 10.0;
constexpr double kBottom = 20.0;

struct ConeRun {
  SimulationResult result;
  int cells = 0;
  double cell_mm = 0.0;
};

ConeRun run_cone(int triangles)
{
  const std::filesystem::path config = std::filesystem::path(THERMOFORM_SOURCE_DIR) / "config";
  const MaterialProfile material = resolve_material("pe-1mm", config);
  const MachineProfile machine = resolve_machine("paper-former", config);
  const Mold cone = make_truncated_cone(kHeight, kTop, kBottom, 256, machine);
  const MoldDistance distance(cone);
  SheetMesh sheet = make_sheet_mesh(machine.working_area_x_mm, machine.working_area_y_mm,
                                    bench_triangle_area_mm2(triangles, machine.working_area_x_mm));
  ConeRun run;
  run.cells = static_cast<int>(std::lround(std::sqrt(sheet.triangles.rows() / 2.0)));
  run.cell_mm = machine.working_area_x_mm / run.cells;
  Simulation simulation(std::move(sheet), distance, material, machine);
  run.result = simulation.run();
  return run;
}

// Formed position of the rest point `p` by barycentric interpolation in the grid sheet.
Eigen::Vector3d formed_at(const ConeRun& run, const Eigen::Vector2d& p)
{
  const FormedSheet& f = run.result.formed;
  const int n = run.cells;
  const int i = std::clamp(static_cast<int>(std::floor((p.x() + 55.0) / run.cell_mm)), 0, n - 1);
  const int j = std::clamp(static_cast<int>(std::floor((p.y() + 55.0) / run.cell_mm)), 0, n - 1);
  const Eigen::Index first = 2 * (static_cast<Eigen::Index>(j) * n + i);
  for (Eigen::Index t = first; t < first + 2; ++t) {
    const Eigen::Vector2d a = f.sheet.rest_mm.row(f.sheet.triangles(t, 0));
    const Eigen::Vector2d b = f.sheet.rest_mm.row(f.sheet.triangles(t, 1));
    const Eigen::Vector2d c = f.sheet.rest_mm.row(f.sheet.triangles(t, 2));
    Eigen::Matrix2d m;
    m.col(0) = b - a;
    m.col(1) = c - a;
    const Eigen::Vector2d w = m.inverse() * (p - a);
    if (w.x() >= -1e-9 && w.y() >= -1e-9 && w.sum() <= 1.0 + 1e-9) {
      return (1.0 - w.sum()) * f.positions_mm.row(f.sheet.triangles(t, 0)).transpose() +
             w.x() * f.positions_mm.row(f.sheet.triangles(t, 1)).transpose() +
             w.y() * f.positions_mm.row(f.sheet.triangles(t, 2)).transpose();
    }
  }
  ADD_FAILURE() << "rest point outside the grid";
  return Eigen::Vector3d::Zero();
}

void check_coverage(const ConeRun* coarse_run, const ConeRun* fine_run)
{
  for (const ConeRun* run : {coarse_run, fine_run}) {
    const FormedSheet& f = run->result.formed;
    // Every point of the top and of the lateral surface (1 mm above the base up) has an
    // attached sheet vertex within 1.5 cells.
    int uncovered = 0;
    for (int k = 0; k < 72; ++k) {
      const double angle = 2.0 * std::numbers::pi * k / 72.0;
      const Eigen::Vector2d dir(std::cos(angle), std::sin(angle));
      for (double z = 1.0; z <= kHeight + 1e-9; z += 1.0) {
        const double r = kBottom + (kTop - kBottom) * z / kHeight;
        for (double rr : z < kHeight ? std::vector<double>{r} : std::vector<double>{0.0, 3.0, 6.0, 9.0}) {
          const Eigen::Vector3d surface(rr * dir.x(), rr * dir.y(), z);
          double nearest = 1e9;
          for (Eigen::Index v = 0; v < f.positions_mm.rows(); ++v) {
            if (f.attached_step[static_cast<std::size_t>(v)] >= 0) {
              nearest = std::min(nearest, (f.positions_mm.row(v).transpose() - surface).norm());
            }
          }
          uncovered += nearest > 1.5 * run->cell_mm ? 1 : 0;
        }
      }
    }
    EXPECT_EQ(uncovered, 0) << run->result.formed.sheet.triangles.rows() << " triangles";
    EXPECT_GT(run->result.attached_fraction, 0.97);
  }
}

void check_symmetry(const ConeRun* coarse_run, const ConeRun* fine_run)
{
  for (const ConeRun* run : {coarse_run, fine_run}) {
    const FormedSheet& f = run->result.formed;
    const int n = run->cells;
    EXPECT_EQ(n % 2, 1) << "the alternating-diagonal grid is 90-degree symmetric for odd cell counts";
    double worst = 0.0;
    const Eigen::Matrix3d quarter =
        Eigen::AngleAxisd(std::numbers::pi / 2.0, Eigen::Vector3d::UnitZ()).matrix();
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i <= n; ++i) {
        const int v = j * (n + 1) + i;
        const int w = i * (n + 1) + (n - j);  // rest (x, y) -> (-y, x)
        const Eigen::Vector3d rotated = quarter * f.positions_mm.row(v).transpose();
        worst = std::max(worst, (rotated - f.positions_mm.row(w).transpose()).norm());
      }
    }
    EXPECT_LT(worst, 0.2) << n << " cells";
  }
}

void check_thickness(const ConeRun* coarse_run, const ConeRun* fine_run)
{
  for (const ConeRun* run : {coarse_run, fine_run}) {
    const FormedSheet& f = run->result.formed;
    double low_sum = 0.0;
    double high_sum = 0.0;
    int low = 0;
    int high = 0;
    Eigen::Index thinnest = 0;
    for (Eigen::Index t = 0; t < f.sheet.triangles.rows(); ++t) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        c += f.positions_mm.row(f.sheet.triangles(t, k)).transpose() / 3.0;
      }
      const double rho = std::hypot(c.x(), c.y());
      const double lateral_r = kBottom + (kTop - kBottom) * c.z() / kHeight;
      if (std::abs(rho - lateral_r) < 2.0 && c.z() > 1.0 && c.z() < 10.0) {
        low_sum += f.thickness_mm[t];
        ++low;
      }
      if (std::abs(rho - lateral_r) < 2.0 && c.z() > 20.0 && c.z() < 29.0) {
        high_sum += f.thickness_mm[t];
        ++high;
      }
      if (f.thickness_mm[t] < f.thickness_mm[thinnest]) {
        thinnest = t;
      }
    }
    EXPECT_GT(low, 0);
    EXPECT_GT(high, 0);
    if (low == 0 || high == 0) {
      continue;
    }
    EXPECT_LT(low_sum / low, high_sum / high);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      c += f.positions_mm.row(f.sheet.triangles(thinnest, k)).transpose() / 3.0;
    }
    EXPECT_LT(c.z(), 0.5 * kHeight) << "thinnest triangle at z = " << c.z();
  }
}

void check_convergence(const ConeRun* coarse_run, const ConeRun* fine_run)
{
  // 40k triangles would take minutes per run with the current solver; 2.5k vs 10k is checked.
  const FormedSheet& coarse = coarse_run->result.formed;
  double worst = 0.0;
  for (Eigen::Index v = 0; v < coarse.positions_mm.rows(); ++v) {
    const Eigen::Vector2d rest = coarse.sheet.rest_mm.row(v).transpose();
    worst = std::max(worst, (formed_at(*fine_run, rest) - coarse.positions_mm.row(v).transpose()).norm());
  }
  EXPECT_LT(worst, 0.5);
}

// One test case: ctest runs every case in its own process, and the two runs
// take most of the time.
TEST(PaperCone, FormsTopAndLateralSurfaceSymmetricallyThinnestNearTheBaseAndConverges)
{
  const ConeRun coarse = run_cone(2500);
  const ConeRun fine = run_cone(10000);
  {
    SCOPED_TRACE("coverage");
    check_coverage(&coarse, &fine);
  }
  {
    SCOPED_TRACE("symmetry");
    check_symmetry(&coarse, &fine);
  }
  {
    SCOPED_TRACE("thickness");
    check_thickness(&coarse, &fine);
  }
  {
    SCOPED_TRACE("mesh convergence");
    check_convergence(&coarse, &fine);
  }
}

}  // namespace
}  // namespace thermoform::sim
