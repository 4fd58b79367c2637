// Broken model files as a user makes them by hand: the error names the file, the line and what is
// wrong, not a consequence ("no triangles"). Also every input the fuzzers found (tests/fuzz/regressions).
#include "mesh/model_file_checks.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "mesh/mesh_soup.hpp"
#include "support/mold_test_meshes.hpp"

using thermoform::sim::InputError;
using thermoform::sim::detail::read_mesh_file;
using thermoform::sim::test_meshes::TempDir;

namespace {

/// The message read_mesh_file throws for `text` saved as `name`, without the path, or "" when it reads.
std::string problem(const std::string& name, const std::string& text)
{
  TempDir dir;
  const auto file = dir.write(name, text);
  try {
    (void)read_mesh_file(file.string());
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(file.string() + ": ", 0), 0U) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    return what.substr(file.string().size() + 2);
  }
  return "";
}

const char* tetra_stl = R"(solid t
facet normal 0 0 -1
outer loop
vertex 0 0 0
vertex 0 10 0
vertex 10 0 0
endloop
endfacet
endsolid t
)";

std::string replace(std::string text, const std::string& from, const std::string& to)
{
  text.replace(text.find(from), from.size(), to);
  return text;
}

const char* square_off = "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";

const char* ply_header =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

}  // namespace

TEST(ModelFileChecks, AsciiStlVertexWithTwoCoordinatesNamesTheLine)
{
  EXPECT_EQ(problem("a.stl", tetra_stl), "");
  EXPECT_EQ(problem("a.stl", replace(tetra_stl, "vertex 0 0 0", "vertex 1 2")),
            "line 4: 'vertex' needs 3 coordinates, found 2 ('vertex 1 2')");
  EXPECT_EQ(problem("a.stl", replace(tetra_stl, "vertex 0 10 0", "vertex 0 1O 0")),
            "line 5: '1O' is not a number ('vertex 0 1O 0')");
  EXPECT_EQ(problem("a.stl", replace(tetra_stl, "outer loop", "outer lop")),
            "line 3: expected 'outer loop', found 'outer lop'");
  EXPECT_EQ(problem("a.stl", replace(tetra_stl, "vertex 10 0 0\n", "")),
            "line 6: the facet of line 2 has 2 vertices, a triangle needs 3");
  EXPECT_EQ(problem("a.stl", replace(tetra_stl, "endloop", "vertex 1 1 1")),
            "line 7: the facet of line 2 has more than 3 vertices");
  EXPECT_EQ(problem("a.stl", replace(tetra_stl, "endfacet\nendsolid t\n", "")),
            "the file ends inside the facet of line 2");
  EXPECT_EQ(problem("a.stl", "solid empty\nendsolid empty\n"), "an ASCII STL without facets");
}

TEST(ModelFileChecks, BinaryStlWhoseSizeDisagreesWithItsCount)
{
  std::string binary(84 + 50, '\0');
  binary[80] = 2;  // says 2 triangles, holds 1
  EXPECT_EQ(problem("b.stl", binary),
            "binary STL header says 2 triangles (184 bytes) but the file has 134 bytes");
  EXPECT_EQ(problem("b.stl", "abc"),
            "neither an ASCII STL (does not start with 'solid') nor a binary STL (3 bytes, shorter than the "
            "84-byte header)");
}

TEST(ModelFileChecks, OffLinesAreChecked)
{
  EXPECT_EQ(problem("s.off", square_off), "");
  EXPECT_EQ(problem("s.off", "this is not an OFF file\n"),
            "line 1: expected an OFF header ([ST][C][N]OFF), found 'this is not an OFF file'");
  EXPECT_EQ(problem("s.off", replace(square_off, "1 1 0\n", "1 1\n")),
            "line 5: vertex 2 needs 3 coordinates, found 2 ('1 1')");
  // A value more than the header declares (OpenMesh would read it as the next vertex's x).
  EXPECT_EQ(problem("s.off", replace(square_off, "1 1 0\n", "1 1 0 7\n")),
            "line 5: vertex 2 has 4 values, but a 'OFF' vertex is x y z ('1 1 0 7')");
  // With a colour (C) 1 to 4 more, with normals (N) 3 more.
  EXPECT_EQ(problem("s.off", "COFF\n4 1 0\n0 0 0 1\n1 0 0 0.5 0.5 0.5\n1 1 0 7\n0 1 0 1 1 1 1\n4 0 1 2 3\n"),
            "");
  EXPECT_EQ(problem("s.off", replace(square_off, "OFF\n", "NOFF\n")),
            "line 3: vertex 0 has 3 values, but a 'NOFF' vertex is x y z nx ny nz ('0 0 0')");
  EXPECT_EQ(problem("s.off", replace(square_off, "4 0 1 2 3", "4 0 1 2 4")),
            "line 7: face 0 refers to vertex '4', the file has vertices 0..3");
  EXPECT_EQ(problem("s.off", replace(square_off, "4 0 1 2 3", "4 0 1 2")),
            "line 7: face 0 declares 4 corners but lists 3");
  EXPECT_EQ(problem("s.off", replace(square_off, "4 0 1 2 3\n", "")), "the file ends after 0 of 1 faces");
  // A face colour only under a C header: OpenMesh reads the rest of a face line only then.
  EXPECT_EQ(problem("s.off", replace(square_off, "4 0 1 2 3", "4 0 1 2 3 255 0 0")),
            "line 7: face 0 has 3 more values after its 4 corners; a face colour needs a C header (COFF), an "
            "'OFF' face has none ('4 0 1 2 3 255 0 0')");
  EXPECT_EQ(problem("s.off", "COFF\n4 1 0\n0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n4 0 1 2 3 255 0 0\n"), "");
  // OpenMesh reads three counts whatever the line holds.
  EXPECT_EQ(problem("s.off", replace(square_off, "4 1 0", "4 1")),
            "line 2: expected the three counts 'vertices faces edges' (edges may be 0), found '4 1'");
  EXPECT_EQ(problem("s.off", replace(square_off, "4 1 0", "4 x 0")),
            "line 2: the counts must be non-negative integers, found '4 x 0'");
  EXPECT_EQ(problem("s.off", replace(square_off, "4 1 0", "4 99999999 0")),
            "line 2: 4 vertices and 99999999 faces cannot fit in a 51-byte file");
  EXPECT_EQ(problem("s.off", replace(square_off, "OFF\n4 1 0", "OFF 4 1 0")),
            "line 1: put the counts on the line after 'OFF' ('OFF 4 1 0')");
  EXPECT_EQ(problem("s.off", std::string("OFF BINARY\n\0\0\0\x04\0\0\0\x01\0\0\0\0", 23)),
            "line 1: binary OFF is not supported: save the model as ASCII OFF, STL or PLY");
  EXPECT_EQ(problem("s.off", replace(square_off, "OFF\n", "OFF\n# made by hand\n")),
            "line 2: comments ('#') are not supported in OFF files here; remove the line");
}

TEST(ModelFileChecks, PlyHeaderAndLinesAreChecked)
{
  const std::string good = std::string(ply_header) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_EQ(problem("p.ply", good), "");
  EXPECT_EQ(problem("p.ply", replace(good, "1 0 0\n", "1 0\n")),
            "line 11: vertex 1 has too few values for its properties ('1 0')");
  EXPECT_EQ(problem("p.ply", replace(good, "3 0 1 2", "3 0 1 3")),
            "line 13: face 0 refers to vertex '3', the file has vertices 0..2");
  EXPECT_EQ(problem("p.ply", replace(good, "3 0 1 2", "3 0 1")),
            "line 13: face 0: the list vertex_indices declares 3 values but the line has fewer ('3 0 1')");
  EXPECT_EQ(problem("p.ply", replace(good, "3 0 1 2\n", "")), "the file ends after 0 of 1 face lines");
  EXPECT_EQ(problem("p.ply", replace(good, "property float y\n", "")),
            "the vertex element has no property 'y'");
  EXPECT_EQ(problem("p.ply", replace(good, "end_header\n", "")), "line 9: unknown header line '0 0 0'");
  EXPECT_EQ(
      problem("p.ply", replace(good, "element face 1", "format binary_little_endian 1.0\nelement face 1")),
      "line 7: a second 'format' line; the first is line 2");
  EXPECT_EQ(problem("p.ply", replace(good, "element face 1", "element face 4294967296")),
            "line 7: element 'face' declares 4294967296 items, more than the 4294967295 a PLY file can hold "
            "here");
  EXPECT_EQ(problem("p.ply", replace(good, "property float z", "property flaot z")),
            "line 6: unknown type 'flaot'");
  EXPECT_EQ(
      problem("p.ply", replace(good, "ascii 1.0", "ascii !.0")),
      "line 2: expected 'format ascii|binary_little_endian|binary_big_endian 1.0', found 'format ascii !.0'");
  const std::string binary = replace(std::string(ply_header), "ascii", "binary_little_endian") + "0123";
  EXPECT_EQ(problem("p.ply", binary),
            "the header declares 3 vertices and 1 faces, which need at least 37 bytes of binary data, but 4 "
            "bytes follow end_header");
}

// A binary PLY triangle: three float vertices and one face whose list count has type `count_type`.
std::string binary_ply(const std::string& count_type, std::int64_t count, std::array<std::int32_t, 3> corners,
                       bool big_endian = false)
{
  std::string text = "ply\nformat " + std::string(big_endian ? "binary_big_endian" : "binary_little_endian") +
                     " 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                     "element face 1\nproperty list " +
                     count_type + " int vertex_indices\nend_header\n";
  const auto put = [&](const void* value, std::size_t size) {
    const auto* b = static_cast<const char*>(value);
    for (std::size_t k = 0; k < size; ++k) {
      text += b[big_endian ? size - 1 - k : k];  // the host is little-endian
    }
  };
  for (const float v : {0.0F, 0.0F, 0.0F, 10.0F, 0.0F, 0.0F, 0.0F, 10.0F, 0.0F}) {
    put(&v, 4);
  }
  if (count_type == "uchar") {
    const auto c = static_cast<std::uint8_t>(count);
    put(&c, 1);
  } else if (count_type == "float") {
    const auto c = static_cast<float>(count);
    put(&c, 4);
  } else {
    const auto c = static_cast<std::int32_t>(count);
    put(&c, 4);
  }
  for (const std::int32_t corner : corners) {
    put(&corner, 4);
  }
  return text;
}

// OpenMesh sizes a binary list by its count before reading it: every count is checked against the
// bytes left (a count of 2^31 - 1 took 1 GiB), every face index against the vertices.
TEST(ModelFileChecks, BinaryPlyListsAreChecked)
{
  EXPECT_EQ(problem("b.ply", binary_ply("uchar", 3, {0, 1, 2})), "");
  EXPECT_EQ(problem("b.ply", binary_ply("int", 3, {0, 1, 2})), "");
  EXPECT_EQ(problem("b.ply", binary_ply("int", 3, {0, 1, 2}, true)), "");
  EXPECT_EQ(problem("b.ply", binary_ply("int", 2147483647, {0, 1, 2})),
            "face 0: the list vertex_indices declares 2147483647 values, more than the 12 bytes left in the "
            "file hold");
  EXPECT_EQ(problem("b.ply", binary_ply("int", -3, {0, 1, 2})),
            "face 0: the list vertex_indices has a count of type int that is negative");
  EXPECT_EQ(problem("b.ply", binary_ply("float", 3, {0, 1, 2})),
            "face 0: the list vertex_indices has a count of type float that is not an integer");
  EXPECT_EQ(problem("b.ply", binary_ply("int", 3, {0, 1, 3})),
            "face 0 refers to vertex '3', the file has vertices 0..2");
  EXPECT_EQ(problem("b.ply", binary_ply("int", 3, {0, -1, 2}, true)),
            "face 0 refers to vertex '-1', the file has vertices 0..2");
}

TEST(ModelFileChecks, FuzzFindingsAreCleanErrors)
{
  const std::filesystem::path root = std::filesystem::path(THERMOFORM_SOURCE_DIR) / "tests/fuzz/regressions";
  int checked = 0;
  // Target name and the extension its inputs are read under (the glTF target reads .glb).
  const std::array<std::pair<const char*, const char*>, 5> targets{
      {{"stl", "stl"}, {"obj", "obj"}, {"ply", "ply"}, {"off", "off"}, {"gltf", "glb"}}};
  for (const auto& [target, format] : targets) {
    const auto dir = root / (std::string("fuzz_mesh_") + target);
    if (!std::filesystem::is_directory(dir)) {
      continue;
    }
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      std::ifstream in(entry.path(), std::ios::binary);
      std::ostringstream text;
      text << in.rdbuf();
      SCOPED_TRACE(entry.path().string());
      // Read or rejected with an InputError: problem() fails the test on anything else.
      (void)problem(std::string("finding.") + format, text.str());
      ++checked;
    }
  }
  EXPECT_GT(checked, 0);
}
