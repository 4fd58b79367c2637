// The canonical order: the same surface in any vertex and face order comes out the same.

#include "mesh/canonical_order.hpp"

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "mesh/mold_shapes.hpp"
#include "support/mold_test_meshes.hpp"

using namespace thermoform::sim;
using test_meshes::enclosed_volume;

namespace {

// The same surface with its vertices renumbered, its faces shuffled and each face started at
// another corner (the orientation kept).
void scramble(Positions3& vertices, Triangles& faces, unsigned seed)
{
  std::mt19937 random(seed);
  std::vector<int> order(static_cast<std::size_t>(vertices.rows()));
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), random);
  Positions3 moved(vertices.rows(), 3);
  std::vector<int> renumbered(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    moved.row(static_cast<Eigen::Index>(k)) = vertices.row(order[k]);
    renumbered[static_cast<std::size_t>(order[k])] = static_cast<int>(k);
  }
  std::vector<int> face_order(static_cast<std::size_t>(faces.rows()));
  std::iota(face_order.begin(), face_order.end(), 0);
  std::shuffle(face_order.begin(), face_order.end(), random);
  Triangles shuffled(faces.rows(), 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int from = face_order[static_cast<std::size_t>(f)];
    const int turn = static_cast<int>(random() % 3);
    for (int c = 0; c < 3; ++c) {
      shuffled(f, c) = renumbered[static_cast<std::size_t>(faces(from, (c + turn) % 3))];
    }
  }
  vertices = moved;
  faces = shuffled;
}

}  // namespace

TEST(CanonicalOrder, AnyOrderOfTheSameSurfaceComesOutTheSame)
{
  const Mold cone = make_truncated_cone(30.0, 10.0, 20.0, 24);
  Positions3 first_vertices = cone.vertices_mm;
  Triangles first_faces = cone.faces;
  put_in_canonical_order(first_vertices, first_faces);
  for (unsigned seed = 1; seed <= 3; ++seed) {
    Positions3 vertices = cone.vertices_mm;
    Triangles faces = cone.faces;
    scramble(vertices, faces, seed);
    ASSERT_FALSE(faces == cone.faces);
    put_in_canonical_order(vertices, faces);
    EXPECT_TRUE(vertices == first_vertices) << "seed " << seed;
    EXPECT_TRUE(faces == first_faces) << "seed " << seed;
  }
}

TEST(CanonicalOrder, KeepsTheSurfaceAndItsOrientation)
{
  const Mold cone = make_truncated_cone(30.0, 10.0, 20.0, 24);
  Positions3 vertices = cone.vertices_mm;
  Triangles faces = cone.faces;
  put_in_canonical_order(vertices, faces);
  ASSERT_EQ(vertices.rows(), cone.vertices_mm.rows());
  ASSERT_EQ(faces.rows(), cone.faces.rows());
  // The enclosed volume is signed: a face turned inside out would change it.
  EXPECT_NEAR(enclosed_volume(vertices, faces), enclosed_volume(cone.vertices_mm, cone.faces), 1e-9);
  for (Eigen::Index v = 1; v < vertices.rows(); ++v) {
    EXPECT_TRUE(std::lexicographical_compare(vertices.row(v - 1).data(), vertices.row(v - 1).data() + 3,
                                             vertices.row(v).data(), vertices.row(v).data() + 3) ||
                vertices.row(v - 1) == vertices.row(v))
        << "vertex " << v;
  }
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    EXPECT_LT(faces(f, 0), faces(f, 1)) << "face " << f;
    EXPECT_LT(faces(f, 0), faces(f, 2)) << "face " << f;
  }
}
