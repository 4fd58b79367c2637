#pragma once
// Meshes and brute-force references shared by the mold tests.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <string>

#include "thermoform/sim/geometry.hpp"

namespace thermoform::sim::test_meshes {

/// A unit icosphere subdivided `levels` times, scaled to `radius` and centred at the origin.
void icosphere(int levels, double radius, Positions3& vertices, Triangles& faces);

/// A torus (genus 1) around the z axis.
void torus(double major_radius, double minor_radius, int segments_major, int segments_minor,
           Positions3& vertices, Triangles& faces);

/// The 8 corners and 12 triangles of an axis-aligned box [0,sx]x[0,sy]x[0,sz], outward.
void box(double sx, double sy, double sz, Positions3& vertices, Triangles& faces);

/// Distance from p to the closest point of all triangles, by brute force (independent of CGAL).
double brute_force_distance(const Positions3& vertices, const Triangles& faces, const Eigen::Vector3d& p);

/// Signed volume enclosed by the faces (positive when outward oriented).
double enclosed_volume(const Positions3& vertices, const Triangles& faces);

/// A fresh empty directory under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  /// Writes `text` to path()/name (creating folders) and returns the full path.
  std::filesystem::path write(const std::string& name, const std::string& text) const;

 private:
  std::filesystem::path path_;
};

/// The shared test meshes: ../shared/data/meshes next to the repository, or
/// $THERMOFORM_SHARED_DATA_DIR/meshes (a worktree elsewhere). A user's fresh clone has none of them.
std::filesystem::path shared_meshes_dir();

}  // namespace thermoform::sim::test_meshes

/// In a test body: skips the test, saying why, when the shared file `path` is absent.
#define SKIP_WITHOUT_SHARED_FILE(path)                                                                \
  do {                                                                                                \
    if (!std::filesystem::exists(path)) {                                                             \
      GTEST_SKIP() << (path) << " is absent (the shared test data is not installed on this machine)"; \
    }                                                                                                 \
  } while (false)
