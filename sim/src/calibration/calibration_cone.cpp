// The truncated-cone simulation the calibration searches over.
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "thermoform/sim/calibration.hpp"
#include "thermoform/sim/errors.hpp"

#include "mesh/mold_loader.hpp"
#include "mesh/mold_shapes.hpp"
#include "pipeline/plan_pipeline.hpp"

namespace thermoform::sim {

SheetPointMap::SheetPointMap(const SheetMesh& sheet, const std::vector<Eigen::Vector2d>& points_mm)
{
  triangle_.reserve(points_mm.size());
  weights_.reserve(points_mm.size());
  for (const Eigen::Vector2d& p : points_mm) {
    // Measured points are few (tens): a linear scan over the triangles is simpler than a grid and cheap.
    int found = -1;
    Eigen::Vector3d best_w = Eigen::Vector3d::Zero();
    double best_min = -std::numeric_limits<double>::infinity();
    for (int t = 0; t < sheet.triangles.rows(); ++t) {
      const Eigen::Vector2d a = sheet.rest_mm.row(sheet.triangles(t, 0)).transpose();
      const Eigen::Vector2d b = sheet.rest_mm.row(sheet.triangles(t, 1)).transpose();
      const Eigen::Vector2d c = sheet.rest_mm.row(sheet.triangles(t, 2)).transpose();
      Eigen::Matrix2d m;
      m << b - a, c - a;
      const Eigen::Vector2d uv = m.inverse() * (p - a);
      const Eigen::Vector3d w(1 - uv.x() - uv.y(), uv.x(), uv.y());
      if (w.minCoeff() > best_min) {
        best_min = w.minCoeff();
        best_w = w;
        found = t;
      }
      if (best_min >= 0) {
        break;
      }
    }
    if (found < 0 || best_min < -1e-9) {
      throw InputError(
          fmt::format("sheet point ({:.2f}, {:.2f}) mm lies outside the sheet mesh", p.x(), p.y()));
    }
    triangle_.emplace_back(sheet.triangles(found, 0), sheet.triangles(found, 1), sheet.triangles(found, 2));
    weights_.push_back(best_w.cwiseMax(0.0) / best_w.cwiseMax(0.0).sum());
  }
}

std::vector<Eigen::Vector3d> SheetPointMap::formed(const Positions3& positions_mm) const
{
  std::vector<Eigen::Vector3d> out(triangle_.size());
  for (std::size_t k = 0; k < triangle_.size(); ++k) {
    out[k] = Eigen::Vector3d::Zero();
    for (int c = 0; c < 3; ++c) {
      out[k] += weights_[k][c] * positions_mm.row(triangle_[k][c]).transpose();
    }
  }
  return out;
}

PointSimulator make_cone_point_simulator(const Measurements& measurements, const MaterialProfile& base,
                                         const MachineProfile& machine, double max_triangle_area_mm2)
{
  auto setup =
      make_forming_setup(make_truncated_cone(measurements.cone.height_mm, measurements.cone.top_radius_mm,
                                             measurements.cone.bottom_radius_mm, 128, machine),
                         machine, max_triangle_area_mm2);
  std::vector<Eigen::Vector2d> sheet_points;
  sheet_points.reserve(measurements.points.size());
  for (const MeasuredPoint& p : measurements.points) {
    sheet_points.push_back(p.sheet_mm);
  }
  auto points = std::make_shared<const SheetPointMap>(setup->sheet, sheet_points);

  return [setup, points, base](double sigma0_pa, double hardening_pa) {
    MaterialProfile material = base;
    material.yield_stress_pa = sigma0_pa;
    material.hardening_pa = hardening_pa;
    SimulationSettings settings;
    settings.threads = 1;  // the grid search already runs one simulation per core
    const SimulationResult result = PlanPipeline(setup, material, settings).simulate();
    SimulatedPoints out;
    out.ok = true;
    if (!result.converged) {
      // A run that did not converge still has a position; keep it but say so in the record.
      out.failure = "Newton did not converge in every step";
    }
    out.formed_mm = points->formed(result.formed.positions_mm);
    return out;
  };
}

void write_calibration_mold(const std::filesystem::path& path, const MachineProfile& machine,
                            double height_mm, double top_radius_mm, double bottom_radius_mm, int segments)
{
  write_stl(make_truncated_cone(height_mm, top_radius_mm, bottom_radius_mm, segments, machine), path, false);
}

}  // namespace thermoform::sim
