#pragma once
// What the geometric checks and the simulation's findings share: the per-face rule a mold face breaks,
// joining faces into regions, and the order findings are reported in.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "thermoform/sim/formability.hpp"
#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"

namespace thermoform::sim::formability {

enum class FaceRule : std::uint8_t { none, undercut, shadowed, draft };

struct FaceGeometry {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double area_mm2 = 0.0;
};

/// Per mold face: its geometry, the rule it breaks (seen along the pull direction +z) and the rule's
/// measured value (draft in degrees; for a shadowed face the depth under its cover, mm).
struct FaceRules {
  std::vector<FaceGeometry> faces;
  std::vector<FaceRule> rule;
  std::vector<double> measured;
};
[[nodiscard]] FaceRules classify_mold_faces(const Mold& mold, const MachineProfile& machine);

/// Per face of `triangles`, the root of its region: edge-adjacent faces with the same non-zero
/// `label` share a root; a face labelled 0 is its own root.
[[nodiscard]] std::vector<int> edge_connected_regions(const Triangles& triangles,
                                                      const std::vector<std::uint8_t>& label);

[[nodiscard]] std::string format_position(const Eigen::Vector3d& p);

/// Worst severity first, then by kind (fit, reach, sheet, colour), then largest area first.
void sort_findings(std::vector<FormabilityFinding>& findings);

}  // namespace thermoform::sim::formability
