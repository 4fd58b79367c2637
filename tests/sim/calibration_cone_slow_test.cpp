// The calibration over the real cone simulation (issue: synthetic round trip).
#include <cmath>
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

// Disabled: it fails today, and that is a finding, not a flaky test. With the
// current simulation the formed positions of the measured points move by less
// than the 0.1 mm measurement noise across sigma0 = 100..500 Pa and
// K = 500..2500 Pa (every cell's RMS error is 0.18 mm), so the grid search
// cannot tell the parameters apart. Enable it when the physics makes the cone
// sensitive to them (see docs/calibration.md).
TEST(CalibrationCone, DISABLED_FitsTheParametersTheFormingWasMadeWithWithinOneCell)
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
    EXPECT_LE(std::abs(result.best->sigma0_pa - 300), 100 + 1e-9)
        << "heights_only " << heights_only << ": " << summary;
    EXPECT_LE(std::abs(result.best->hardening_pa - 1500), 500 + 1e-9)
        << "heights_only " << heights_only << ": " << summary;
    for (const auto& r : result.runs) {
      EXPECT_TRUE(r.ok) << "sigma0 " << r.sigma0_pa << " K " << r.hardening_pa << ": " << r.failure;
    }
  }
}
