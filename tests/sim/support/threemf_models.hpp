#pragma once
// A small textured 3MF package written with lib3mf for the 3MF reader's tests.

#include <filesystem>

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim::testing {

/// Writes `vertices` (in the package's `unit`: "mm", "cm", "m" or "in"; +Z up) and `faces` as one mesh
/// object and one build item moved by `build_offset`, textured (texture2dgroup) with
/// red_over_blue_png() stored in the package: corners of faces whose normal points up (+Z) sample the
/// red row, the others the blue row. With `texture = false`, no texture and no UVs.
void write_textured_3mf(const std::filesystem::path& path, const Positions3& vertices, const Triangles& faces,
                        const char* unit = "mm",
                        const Eigen::Vector3d& build_offset = Eigen::Vector3d::Zero(), bool texture = true);

}  // namespace thermoform::sim::testing
