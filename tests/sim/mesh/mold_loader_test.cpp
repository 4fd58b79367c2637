// load_mold / place_mold: every format, placement options, closing, and each bad input's message.

#include "mesh/mold_loader.hpp"

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "distance/mold_distance.hpp"
#include "support/mold_test_meshes.hpp"

using namespace thermoform::sim;
using test_meshes::enclosed_volume;
using test_meshes::TempDir;

namespace {

/// The message of the InputError `load` throws, or "" when it throws none.
template <typename Load>
std::string error_of(Load&& load)
{
  try {
    load();
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

std::string load_error(const std::filesystem::path& path, const MoldLoadOptions& options = {},
                       const MachineProfile& machine = {})
{
  return error_of([&] { (void)load_mold(path, options, machine); });
}

std::string place_error(const Positions3& vertices, const Triangles& faces,
                        const MoldLoadOptions& options = {}, const MachineProfile& machine = {})
{
  return error_of([&] { (void)place_mold(vertices, faces, options, machine, "mesh"); });
}

const char* cube_off = R"(OFF
8 6 0
0 0 0
10 0 0
0 10 0
10 10 0
0 0 10
10 0 10
0 10 10
10 10 10
4 0 2 3 1
4 4 5 7 6
4 0 1 5 4
4 2 6 7 3
4 0 4 6 2
4 1 3 7 5
)";

std::string ascii_stl_of_box(double size)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(size, size, size, v, f);
  std::string text = "solid box\n";
  for (Eigen::Index t = 0; t < f.rows(); ++t) {
    text += "facet normal 0 0 0\n outer loop\n";
    for (int k = 0; k < 3; ++k) {
      text += "  vertex " + std::to_string(v(f(t, k), 0)) + " " + std::to_string(v(f(t, k), 1)) + " " +
              std::to_string(v(f(t, k), 2)) + "\n";
    }
    text += " endloop\nendfacet\n";
  }
  return text + "endsolid box\n";
}

Eigen::Vector3d extent(const Mold& mold)
{
  return mold.vertices_mm.colwise().maxCoeff() - mold.vertices_mm.colwise().minCoeff();
}

}  // namespace

TEST(MoldLoader, ReadsAsciiStl)
{
  TempDir dir;
  const auto file = dir.write("box.stl", ascii_stl_of_box(20.0));
  const Mold mold = load_mold(file, {}, MachineProfile{});
  EXPECT_EQ(mold.vertices_mm.rows(), 8);  // corners repeated per facet are welded
  EXPECT_EQ(mold.faces.rows(), 12);
  EXPECT_NEAR(enclosed_volume(mold.vertices_mm, mold.faces), 8000.0, 1e-6);
  EXPECT_EQ(mold.source_path, file.string());
}

TEST(MoldLoader, BinaryStlRoundTripsThroughWriteStl)
{
  TempDir dir;
  const auto off = dir.write("cube.off", cube_off);
  MoldLoadOptions options;
  options.fit_mm = 40.0;
  const Mold mold = load_mold(off, options, MachineProfile{});
  const auto stl = dir.path() / "cube.stl";
  write_stl(mold, stl, /*to_model_coordinates=*/true);
  // Nothing but the STL is left in the folder (the temporary file was renamed).
  EXPECT_EQ(
      std::distance(std::filesystem::directory_iterator(dir.path()), std::filesystem::directory_iterator()),
      2);
  // In model coordinates (the file's 10-unit cube) it loads back to the same mold...
  const Mold again = load_mold(stl, {}, MachineProfile{});
  EXPECT_EQ(again.faces.rows(), 12);
  EXPECT_NEAR((extent(again) - Eigen::Vector3d(10, 10, 10)).norm(), 0.0, 1e-5);
  // ... and in machine mm with the default options.
  write_stl(mold, stl, /*to_model_coordinates=*/false);
  const Mold machine_frame = load_mold(stl, {}, MachineProfile{});
  EXPECT_NEAR((machine_frame.vertices_mm.colwise().minCoeff() - mold.vertices_mm.colwise().minCoeff()).norm(),
              0.0, 1e-4);
  EXPECT_NEAR(enclosed_volume(machine_frame.vertices_mm, machine_frame.faces), 64000.0, 0.1);
}

TEST(MoldLoader, ReadsOffWithQuads)
{
  TempDir dir;
  const Mold mold = load_mold(dir.write("cube.off", cube_off), {}, MachineProfile{});
  EXPECT_EQ(mold.faces.rows(), 12);
  EXPECT_NEAR(enclosed_volume(mold.vertices_mm, mold.faces), 1000.0, 1e-9);
  EXPECT_TRUE(mold.corner_uv.rows() == 0);
}

TEST(MoldLoader, ReadsPlyWithVertexUvs)
{
  TempDir dir;
  std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "property float u\nproperty float v\nelement face 4\nproperty list uchar int "
      "vertex_indices\nend_header\n"
      "0 0 0 0 0\n10 0 0 1 0\n0 10 0 0 1\n0 0 10 0.5 0.5\n"
      "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
  const Mold mold = load_mold(dir.write("tetra.ply", ply), {}, MachineProfile{});
  EXPECT_EQ(mold.faces.rows(), 4);
  EXPECT_NEAR(enclosed_volume(mold.vertices_mm, mold.faces), 1000.0 / 6.0, 1e-9);
  ASSERT_EQ(mold.corner_uv.rows(), 12);
  // Each corner's UV is its vertex's UV: find the corner at the apex (the highest vertex).
  bool found_apex = false;
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (mold.vertices_mm(mold.faces(f, k), 2) > 9.0) {
        EXPECT_NEAR(mold.corner_uv(3 * f + k, 0), 0.5, 1e-6);
        EXPECT_NEAR(mold.corner_uv(3 * f + k, 1), 0.5, 1e-6);
        found_apex = true;
      }
    }
  }
  EXPECT_TRUE(found_apex);
}

TEST(MoldLoader, ReadsObjWithPerCornerUvsAndAWindowsPathTexture)
{
  TempDir dir;
  dir.write("textures/Skin.JPG", "not really a jpeg");
  dir.write("model.mtl", "newmtl skin\nKd 1 1 1\nmap_Kd .\\textures\\Skin.JPG\r\n");
  // A cube whose faces carry their own UVs (corners share positions but not UVs).
  std::string obj = "mtllib model.mtl\n";
  for (int i = 0; i < 8; ++i) {
    obj += "v " + std::to_string((i & 1) * 10) + " " + std::to_string(((i >> 1) & 1) * 10) + " " +
           std::to_string(((i >> 2) & 1) * 10) + "\n";
  }
  obj += "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl skin\n";
  obj +=
      "f 1/1 3/2 4/3 2/4\nf 5/1 6/2 8/3 7/4\nf 1/1 2/2 6/3 5/4\nf 3/1 7/2 8/3 4/4\nf 1/1 5/2 7/3 3/4\nf 2/1 "
      "4/2 8/3 "
      "6/4\n";
  const auto file = dir.write("model.obj", obj);
  const Mold mold = load_mold(file, {}, MachineProfile{});
  EXPECT_EQ(mold.faces.rows(), 12);
  ASSERT_EQ(mold.corner_uv.rows(), 36);
  EXPECT_EQ(mold.texture_path, (dir.path() / "textures" / "Skin.JPG").lexically_normal().string());
  EXPECT_NEAR(enclosed_volume(mold.vertices_mm, mold.faces), 1000.0, 1e-9);
  // Quads are fanned: every triangle carries the first corner's UV (0,0) and two others of the quad.
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    double uv_sum = 0.0;
    for (int k = 0; k < 3; ++k) {
      uv_sum += mold.corner_uv(3 * f + k, 0) + mold.corner_uv(3 * f + k, 1);
    }
    EXPECT_NEAR(uv_sum, 3.0, 1e-9);  // (0,0) + (1,0) + (1,1) or (0,0) + (1,1) + (0,1)
  }
  EXPECT_EQ(model_texture_paths(file), std::vector<std::string>{mold.texture_path});
}

TEST(MoldLoader, ObjWithAMissingTextureLoadsWithANote)
{
  TempDir dir;
  dir.write("m.mtl", "newmtl a\nmap_Kd gone.png\n");
  const auto file = dir.write(
      "m.obj",
      "mtllib m.mtl\nusemtl a\nv 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
  const Mold mold = load_mold(file, {}, MachineProfile{});
  EXPECT_TRUE(mold.texture_path.empty());
  ASSERT_FALSE(mold.notes.empty());
  EXPECT_NE(mold.notes.front().find("gone.png"), std::string::npos);
}

TEST(MoldLoader, PlacesCentredOnTheBed)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(10, 20, 5, v, f);
  v.rowwise() += Eigen::RowVector3d(100.0, -40.0, 7.0);
  const Mold mold = place_mold(v, f, {}, MachineProfile{}, "box");
  const Eigen::Vector3d low = mold.vertices_mm.colwise().minCoeff();
  const Eigen::Vector3d high = mold.vertices_mm.colwise().maxCoeff();
  EXPECT_NEAR(low.z(), 0.0, 1e-12);
  EXPECT_NEAR(low.x() + high.x(), 0.0, 1e-12);
  EXPECT_NEAR(low.y() + high.y(), 0.0, 1e-12);
  EXPECT_NEAR(high.z(), 5.0, 1e-12);
  // The placement maps the model's corner to where it ended up, and back.
  const Eigen::Vector3d corner(100.0, -40.0, 7.0);
  EXPECT_NEAR((mold.placement.to_machine(corner) - Eigen::Vector3d(-5, -10, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((mold.placement.to_model(Eigen::Vector3d(-5, -10, 0)) - corner).norm(), 0.0, 1e-12);
}

TEST(MoldLoader, UnitsScaleTheModel)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(1, 2, 0.5, v, f);
  for (const auto& [units, factor] :
       std::vector<std::pair<std::string, double>>{{"mm", 1.0}, {"cm", 10.0}, {"m", 1000.0}, {"in", 25.4}}) {
    Positions3 scaled = v;
    if (units == "m") {
      scaled /= 100.0;  // 1 cm x 2 cm x 5 mm in metres
    }
    MoldLoadOptions options;
    options.units = units;
    const Mold mold = place_mold(scaled, f, options, MachineProfile{}, "box");
    const double expected_x = units == "m" ? 10.0 : factor;
    EXPECT_NEAR(extent(mold).x(), expected_x, 1e-9) << units;
    EXPECT_NEAR(mold.placement.scale, factor, 1e-12) << units;
  }
  MoldLoadOptions bad;
  bad.units = "furlong";
  EXPECT_EQ(place_error(v, f, bad), "--units: unknown unit 'furlong' (use mm, cm, m or in)");
}

TEST(MoldLoader, FitMmScalesTheLargerHorizontalExtent)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(4, 8, 2, v, f);
  MoldLoadOptions options;
  options.fit_mm = 80.0;
  options.units = "in";  // ignored when fitting
  const Mold mold = place_mold(v, f, options, MachineProfile{}, "box");
  EXPECT_NEAR(extent(mold).y(), 80.0, 1e-9);
  EXPECT_NEAR(extent(mold).x(), 40.0, 1e-9);
  EXPECT_NEAR(extent(mold).z(), 20.0, 1e-9);
  options.fit_mm = -3.0;
  EXPECT_EQ(place_error(v, f, options), "--fit-mm: must be a positive size in mm, got -3");
}

TEST(MoldLoader, UpYTurnsTheModelsYToTheMachinesZ)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(10, 30, 20, v, f);  // 30 along the model's y: its height with y up
  MoldLoadOptions options;
  options.up = 'y';
  const Mold mold = place_mold(v, f, options, MachineProfile{}, "box");
  EXPECT_NEAR(extent(mold).z(), 30.0, 1e-9);
  EXPECT_NEAR(extent(mold).x(), 10.0, 1e-9);
  EXPECT_NEAR(extent(mold).y(), 20.0, 1e-9);
  EXPECT_NEAR(mold.placement.rotation.determinant(), 1.0, 1e-12);  // a rotation, not a mirror
  EXPECT_GT(enclosed_volume(mold.vertices_mm, mold.faces), 0.0);
  options.up = 'x';
  EXPECT_EQ(place_error(v, f, options), "--up: unknown axis 'x' (use z or y)");
}

TEST(MoldLoader, InwardFacesAreFlippedOutward)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(10, 10, 10, v, f);
  f.col(1).swap(f.col(2));
  const Mold mold = place_mold(v, f, {}, MachineProfile{}, "box");
  EXPECT_NEAR(enclosed_volume(mold.vertices_mm, mold.faces), 1000.0, 1e-9);
  // One face turned against its neighbours is re-oriented too.
  test_meshes::box(10, 10, 10, v, f);
  std::swap(f(3, 1), f(3, 2));
  const Mold fixed = place_mold(v, f, {}, MachineProfile{}, "box");
  EXPECT_NEAR(enclosed_volume(fixed.vertices_mm, fixed.faces), 1000.0, 1e-9);
  EXPECT_FALSE(fixed.notes.empty());
}

TEST(MoldLoader, AnOpenMeshWithOneBoundaryLoopIsClosedDownToTheBed)
{
  // A hemisphere-like dome: an icosphere's upper half, open at its equator, lifted 3 mm.
  Positions3 sphere;
  Triangles sphere_faces;
  test_meshes::icosphere(3, 10.0, sphere, sphere_faces);
  std::vector<int> keep;
  for (Eigen::Index t = 0; t < sphere_faces.rows(); ++t) {
    bool above = true;
    for (int k = 0; k < 3; ++k) {
      above = above && sphere(sphere_faces(t, k), 2) > 0.5;
    }
    if (above) {
      keep.push_back(static_cast<int>(t));
    }
  }
  Triangles dome(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t i = 0; i < keep.size(); ++i) {
    dome.row(static_cast<Eigen::Index>(i)) = sphere_faces.row(keep[i]);
  }
  const Mold mold = place_mold(sphere, dome, {}, MachineProfile{}, "dome");
  ASSERT_EQ(mold.closing_faces_begin, static_cast<int>(keep.size()));
  EXPECT_GT(mold.faces.rows(), mold.closing_faces_begin);
  EXPECT_NEAR(mold.vertices_mm.col(2).minCoeff(), 0.0, 1e-12);
  // The closing faces are walls straight down and a flat bottom: all vertices they add lie on the bed.
  const double volume = enclosed_volume(mold.vertices_mm, mold.faces);
  EXPECT_GT(volume, 0.0);
  const MoldDistance distance(mold);
  EXPECT_LT(distance.nearest_on_mold(Eigen::Vector3d(0, 0, 0.2)).signed_distance_mm, 0.0);
  EXPECT_GT(distance.nearest_on_mold(Eigen::Vector3d(0, 0, 10.0)).signed_distance_mm, 0.0);
  ASSERT_FALSE(mold.notes.empty());
  EXPECT_NE(mold.notes.back().find("closed by extruding the boundary straight down to the bed"),
            std::string::npos);
}

TEST(MoldLoader, AnOpenCupFacingUpCannotBeClosed)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(10, 10, 10, v, f);
  Triangles cup = f;
  cup.row(2) = f.row(11);  // drop the two top triangles (rows 2 and 3)
  cup.row(3) = f.row(10);
  cup.conservativeResize(10, 3);
  EXPECT_EQ(place_error(v, cup),
            "mesh: the surface encloses no volume after closing its boundary (does the opening face up?)");
}

TEST(MoldLoader, BadInputsGiveOneLineNamingTheFile)
{
  TempDir dir;
  const auto missing = dir.path() / "nothing.stl";
  EXPECT_EQ(load_error(missing), missing.string() + ": no such file");
  const auto folder = dir.path() / "folder.stl";
  std::filesystem::create_directory(folder);
  EXPECT_EQ(load_error(folder), folder.string() + ": not a regular file");
  const auto text = dir.write("model.step", "ISO-10303-21;");
  EXPECT_EQ(
      load_error(text),
      text.string() + ": unknown model format '.step' (use .stl, .obj, .ply, .off, .gltf, .glb or .3mf)");
  const auto empty = dir.write("empty.stl", "");
  EXPECT_EQ(load_error(empty), empty.string() + ": the file is empty");
  const auto garbage = dir.write("garbage.off", "this is not an OFF file\n");
  EXPECT_EQ(
      load_error(garbage),
      garbage.string() + ": line 1: expected an OFF header ([ST][C][N]OFF), found 'this is not an OFF file'");
  const auto points = dir.write("points.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n");
  EXPECT_EQ(load_error(points), points.string() + ": no triangles");
  const auto nan =
      dir.write("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
  EXPECT_EQ(load_error(nan), nan.string() + ": vertex 2 has a NaN or infinite coordinate");
  const auto inf = dir.write("inf.obj", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_EQ(load_error(inf), inf.string() + ": vertex 1 has a NaN or infinite coordinate");
  const auto bad_index = dir.write("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
  EXPECT_EQ(load_error(bad_index),
            bad_index.string() + ": line 4: face refers to a missing vertex or texture coordinate");
  if (::geteuid() != 0) {  // root reads everything
    const auto locked = dir.write("locked.off", cube_off);
    std::filesystem::permissions(locked, std::filesystem::perms::none);
    EXPECT_EQ(load_error(locked), locked.string() + ": cannot read the file");
  }
}

TEST(MoldLoader, NonManifoldEdgesAreCountedWithTheFirstVertex)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(10, 10, 10, v, f);
  // A fin: a third and fourth triangle on the bottom edge 0-1.
  v.conservativeResize(10, 3);
  v.row(8) << 5, -5, -5;
  v.row(9) << 5, 5, -8;
  f.conservativeResize(14, 3);
  f.row(12) << 0, 1, 8;
  f.row(13) << 1, 0, 9;
  EXPECT_EQ(place_error(v, f),
            "mesh: 1 non-manifold edge (first at vertex 0): more than two triangles share an edge");
}

TEST(MoldLoader, TwoBoxesTouchingAtAVertexAreNonManifold)
{
  Positions3 a;
  Triangles fa;
  test_meshes::box(10, 10, 10, a, fa);
  Positions3 v(15, 3);
  v.topRows(8) = a;
  // A second box sharing vertex 7 (10, 10, 10) of the first.
  int next = 8;
  std::array<int, 8> index{};
  for (int i = 0; i < 8; ++i) {
    const Eigen::RowVector3d p = a.row(i) + Eigen::RowVector3d(10, 10, 10);
    if (i == 0) {
      index[0] = 7;
    } else {
      v.row(next) = p;
      index[static_cast<std::size_t>(i)] = next++;
    }
  }
  Triangles f(24, 3);
  f.topRows(12) = fa;
  for (int t = 0; t < 12; ++t) {
    for (int k = 0; k < 3; ++k) {
      f(12 + t, k) = index[static_cast<std::size_t>(fa(t, k))];
    }
  }
  EXPECT_EQ(place_error(v, f),
            "mesh: 1 non-manifold vertex (surfaces touching at a point; first is vertex 7)");
}

TEST(MoldLoader, AnOpenTubeHasTwoBoundaryLoops)
{
  const int n = 16;
  Positions3 v(2 * n, 3);
  Triangles f(2 * n, 3);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * i / n;
    v.row(i) << 10 * std::cos(a), 10 * std::sin(a), 0;
    v.row(n + i) << 10 * std::cos(a), 10 * std::sin(a), 10;
    const int j = (i + 1) % n;
    f.row(2 * i) << i, j, n + j;
    f.row(2 * i + 1) << i, n + j, n + i;
  }
  EXPECT_EQ(place_error(v, f),
            "mesh: open mesh with 2 boundary loops; only a mesh with one boundary loop can be closed");
}

TEST(MoldLoader, ATorusIsRejectedAsGenusOne)
{
  Positions3 v;
  Triangles f;
  test_meshes::torus(20, 5, 32, 12, v, f);
  EXPECT_EQ(place_error(v, f),
            "mesh: genus 1 surface (1 handle); the paper's method handles genus-0 molds only");
}

TEST(MoldLoader, SeveralPartsAreRejected)
{
  Positions3 a;
  Triangles fa;
  test_meshes::box(10, 10, 10, a, fa);
  Positions3 v(16, 3);
  v.topRows(8) = a;
  v.bottomRows(8) = a.rowwise() + Eigen::RowVector3d(20, 0, 0);
  Triangles f(24, 3);
  f.topRows(12) = fa;
  f.bottomRows(12) = fa.array() + 8;
  EXPECT_EQ(place_error(v, f),
            "mesh: 2 separate parts (0 of them open); a mold must be one connected surface: merge the parts "
            "into one "
            "solid first");
}

TEST(MoldLoader, TheMoldMustFitTheMachine)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(120, 50, 10, v, f);
  MachineProfile machine;
  machine.name = "paper-former";
  EXPECT_EQ(place_error(v, f, {}, machine),
            "mesh: footprint 120.0 x 50.0 mm is larger than the working area 110 x 110 mm of machine "
            "paper-former (use "
            "--units or --fit-mm)");
  test_meshes::box(50, 50, 60, v, f);
  EXPECT_EQ(
      place_error(v, f, {}, machine),
      "mesh: height 60.0 mm exceeds the maximum draw depth 50 mm of machine paper-former (use --units or "
      "--fit-mm)");
  MoldLoadOptions fit;
  fit.fit_mm = 30.0;
  EXPECT_EQ(place_error(v, f, fit, machine), "");
}

TEST(MoldLoader, DegenerateTrianglesAreDroppedWithANote)
{
  Positions3 v;
  Triangles f;
  test_meshes::box(10, 10, 10, v, f);
  f.conservativeResize(13, 3);
  f.row(12) << 4, 4, 5;
  const Mold mold = place_mold(v, f, {}, MachineProfile{}, "box");
  EXPECT_EQ(mold.faces.rows(), 12);
  ASSERT_FALSE(mold.notes.empty());
  EXPECT_EQ(mold.notes.front(), "dropped 1 triangles with repeated corners");
}
