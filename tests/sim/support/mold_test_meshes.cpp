#include "mold_test_meshes.hpp"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <vector>

namespace thermoform::sim::test_meshes {

void icosphere(int levels, double radius, Positions3& vertices, Triangles& faces)
{
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) {
    p.normalize();
  }
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> middle;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = middle.find(key);
      if (it != middle.end()) {
        return it->second;
      }
      v.push_back((v[static_cast<std::size_t>(a)] + v[static_cast<std::size_t>(b)]).normalized());
      const int index = static_cast<int>(v.size()) - 1;
      middle.emplace(key, index);
      return index;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& tri : f) {
      const int a = mid(tri[0], tri[1]);
      const int b = mid(tri[1], tri[2]);
      const int c = mid(tri[2], tri[0]);
      next.push_back({tri[0], a, c});
      next.push_back({tri[1], b, a});
      next.push_back({tri[2], c, b});
      next.push_back({a, b, c});
    }
    f = std::move(next);
  }
  vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) {
    vertices.row(static_cast<Eigen::Index>(i)) = radius * v[i].transpose();
  }
  faces.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < f.size(); ++i) {
    faces.row(static_cast<Eigen::Index>(i)) << f[i][0], f[i][1], f[i][2];
  }
}

void torus(double major_radius, double minor_radius, int segments_major, int segments_minor,
           Positions3& vertices, Triangles& faces)
{
  vertices.resize(segments_major * segments_minor, 3);
  faces.resize(2 * segments_major * segments_minor, 3);
  auto index = [&](int i, int j) { return (i % segments_major) * segments_minor + (j % segments_minor); };
  for (int i = 0; i < segments_major; ++i) {
    const double u = 2.0 * std::numbers::pi * i / segments_major;
    for (int j = 0; j < segments_minor; ++j) {
      const double w = 2.0 * std::numbers::pi * j / segments_minor;
      const double r = major_radius + minor_radius * std::cos(w);
      vertices.row(index(i, j)) << r * std::cos(u), r * std::sin(u), minor_radius * std::sin(w);
    }
  }
  int f = 0;
  for (int i = 0; i < segments_major; ++i) {
    for (int j = 0; j < segments_minor; ++j) {
      faces.row(f++) << index(i, j), index(i + 1, j), index(i + 1, j + 1);
      faces.row(f++) << index(i, j), index(i + 1, j + 1), index(i, j + 1);
    }
  }
}

void box(double sx, double sy, double sz, Positions3& vertices, Triangles& faces)
{
  vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i) {
    vertices.row(i) << ((i & 1) ? sx : 0.0), ((i & 2) ? sy : 0.0), ((i & 4) ? sz : 0.0);
  }
  faces.resize(12, 3);
  faces << 0, 2, 1, 1, 2, 3,  // bottom (z = 0), facing down
      4, 5, 6, 5, 7, 6,       // top
      0, 1, 4, 1, 5, 4,       // y = 0
      2, 6, 3, 3, 6, 7,       // y = sy
      0, 4, 2, 2, 4, 6,       // x = 0
      1, 3, 5, 3, 7, 5;       // x = sx
}

namespace {

/// Closest point on a triangle by minimising over the face plane and the three edges.
double point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c)
{
  const Eigen::Vector3d n = (b - a).cross(c - a);
  auto segment = [&](const Eigen::Vector3d& s, const Eigen::Vector3d& e) {
    const Eigen::Vector3d d = e - s;
    const double t = std::clamp((p - s).dot(d) / d.squaredNorm(), 0.0, 1.0);
    return (p - (s + t * d)).norm();
  };
  double best = std::min({segment(a, b), segment(b, c), segment(c, a)});
  if (n.squaredNorm() > 0.0) {
    const Eigen::Vector3d unit = n.normalized();
    const Eigen::Vector3d q = p - unit * unit.dot(p - a);
    const bool inside = (b - a).cross(q - a).dot(n) >= 0.0 && (c - b).cross(q - b).dot(n) >= 0.0 &&
                        (a - c).cross(q - c).dot(n) >= 0.0;
    if (inside) {
      best = std::min(best, (p - q).norm());
    }
  }
  return best;
}

}  // namespace

double brute_force_distance(const Positions3& vertices, const Triangles& faces, const Eigen::Vector3d& p)
{
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    best = std::min(best, point_triangle_distance(p, vertices.row(faces(f, 0)).transpose(),
                                                  vertices.row(faces(f, 1)).transpose(),
                                                  vertices.row(faces(f, 2)).transpose()));
  }
  return best;
}

double enclosed_volume(const Positions3& vertices, const Triangles& faces)
{
  double volume6 = 0.0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0)).transpose();
    const Eigen::Vector3d b = vertices.row(faces(f, 1)).transpose();
    const Eigen::Vector3d c = vertices.row(faces(f, 2)).transpose();
    volume6 += a.dot(b.cross(c));
  }
  return volume6 / 6.0;
}

TempDir::TempDir()
{
  static std::atomic<int> counter{0};
  path_ = std::filesystem::temp_directory_path() /
          ("thermoform-mold-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir()
{
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

std::filesystem::path TempDir::write(const std::string& name, const std::string& text) const
{
  const auto file = path_ / name;
  std::filesystem::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << text;
  return file;
}

std::filesystem::path shared_meshes_dir()
{
  if (const char* dir = std::getenv("THERMOFORM_SHARED_DATA_DIR"); dir != nullptr && *dir != '\0') {
    return std::filesystem::path(dir) / "meshes";
  }
  return std::filesystem::path(THERMOFORM_SOURCE_DIR) / ".." / "shared" / "data" / "meshes";
}

}  // namespace thermoform::sim::test_meshes
