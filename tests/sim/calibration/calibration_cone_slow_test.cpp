// The calibration over the real cone simulation (issue: synthetic round trip).
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "thermoform/sim/calibration.hpp"
#include "thermoform/sim/profile_loader.hpp"

namespace {

using thermoform::sim::CalibrationGrid;
using thermoform::sim::Measurements;

struct Profiles {
  thermoform::sim::MaterialProfile material;
  thermoform::sim::MachineProfile machine;
};

Profiles default_profiles()
{
  const auto config = thermoform::sim::default_config_dir();
  return {thermoform::sim::resolve_material("pe-1mm", config),
          thermoform::sim::resolve_machine("paper-former", config)};
}

// Grid crossings on the part of the sheet that lands on the cone and around it.
Measurements sheet_points()
{
  Measurements m;
  m.source = "synthetic";
  for (double r : {0.0, 6.0, 12.0, 18.0, 24.0, 30.0}) {
    for (int a = 0; a < (r == 0 ? 1 : 4); ++a) {
      thermoform::sim::MeasuredPoint p;
      p.sheet_mm = {r * std::cos(a * M_PI / 2 + 0.3), r * std::sin(a * M_PI / 2 + 0.3)};
      m.points.push_back(p);
    }
  }
  return m;
}

// "Measure" a forming simulated with known parameters, with 0.1 mm noise.
Measurements measured(const Profiles& p, double area_mm2, double sigma0, double k, bool heights_only)
{
  Measurements m = sheet_points();
  const auto simulate = thermoform::sim::make_cone_point_simulator(m, p.material, p.machine, area_mm2);
  const auto truth = simulate(sigma0, k);
  EXPECT_TRUE(truth.ok);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.1);
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    const Eigen::Vector3d x = truth.formed_mm[i] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    if (heights_only) {
      m.points[i].height_mm = x.z();
    } else {
      m.points[i].formed_mm = x;
    }
  }
  return m;
}

}  // namespace

// The issue asks for sigma0 = 300 Pa, K = 1500 Pa to be fitted back within one
// grid cell. The paper's model cannot do that from the formed geometry: its
// plasticity is rate independent, the pressure is ramped until the sheet has
// attached and the elastic strain (sigma / Y, about 1e-3) is negligible, so
// scaling sigma0 and K together leaves the formed sheet unchanged; and with
// K * plastic strain >> sigma0 the ratio barely matters either. These tests
// assert what holds instead (docs/calibration.md has the numbers).

// The 3D RMS of the 0.1 mm per-axis measurement noise: what a measurement cannot resolve.
constexpr double kNoiseRmsMm = 0.1 * 1.7320508075688772;

TEST(CalibrationCone, ScalingSigma0AndKTogetherMovesTheSheetLessThanTheMeasurementNoise)
{
  const Profiles p = default_profiles();
  Measurements m = sheet_points();
  const auto simulate = thermoform::sim::make_cone_point_simulator(m, p.material, p.machine, 8.0);
  const auto base = simulate(300, 1500);
  ASSERT_TRUE(base.ok);
  for (double scale : {0.5, 2.0}) {
    const auto scaled = simulate(300 * scale, 1500 * scale);
    ASSERT_TRUE(scaled.ok);
    std::vector<Eigen::Vector3d> measured = base.formed_mm;
    for (std::size_t i = 0; i < m.points.size(); ++i) {
      m.points[i].formed_mm = measured[i];
    }
    EXPECT_LT(thermoform::sim::rms_error_mm(m, scaled.formed_mm), kNoiseRmsMm) << "scale " << scale;
  }
}

TEST(CalibrationCone, BestFitReproducesTheFormingWithinTheNoiseAndSaysWhetherItIsDetermined)
{
  const Profiles p = default_profiles();
  constexpr double area = 8.0;
  for (bool heights_only : {false, true}) {
    const Measurements m = measured(p, area, 300, 1500, heights_only);
    CalibrationGrid grid;
    grid.sigma0 = {"sigma0", 100, 500, 5, false};
    grid.hardening = {"K", 500, 2500, 5, false};
    const auto simulate = thermoform::sim::make_cone_point_simulator(m, p.material, p.machine, area);
    thermoform::sim::CalibrationOptions options;
    options.threads = 2;
    const auto result = thermoform::sim::run_calibration(grid, m, simulate, options, nullptr);
    ASSERT_TRUE(result.best);
    const std::string summary = thermoform::sim::calibration_summary_line(result);
    // A height-only point carries one noisy axis instead of three.
    const double noise = heights_only ? 0.1 : kNoiseRmsMm;
    EXPECT_LE(result.best->rms_mm, 1.2 * noise) << summary;
    EXPECT_EQ(summary.find("NOT DETERMINED") == std::string::npos, result.determined) << summary;
    for (const auto& r : result.runs) {
      EXPECT_TRUE(r.ok) << "sigma0 " << r.sigma0_pa << " K " << r.hardening_pa << ": " << r.failure;
    }
    std::printf("heights_only %d: %s (grid spread x%.3f)\n", heights_only ? 1 : 0, summary.c_str(),
                result.grid_spread);
  }
}
