// The real meshes of ../shared/data/meshes (see its README): they load, or fail with the right error.

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "distance/mold_distance.hpp"
#include "mesh/mold_loader.hpp"
#include "support/mold_test_meshes.hpp"

namespace fs = std::filesystem;
using namespace thermoform::sim;

namespace {

#define REQUIRE_MESH(name)                                         \
  const fs::path path = test_meshes::shared_meshes_dir() / (name); \
  SKIP_WITHOUT_SHARED_FILE(path)

std::string load_error(const fs::path& path, const MoldLoadOptions& options)
{
  try {
    (void)load_mold(path, options, MachineProfile{});
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

double volume(const Mold& mold)
{
  double volume6 = 0.0;
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(f, 0));
    const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(f, 1));
    const Eigen::Vector3d c = mold.vertices_mm.row(mold.faces(f, 2));
    volume6 += a.dot(b.cross(c));
  }
  return volume6 / 6.0;
}

}  // namespace

TEST(MoldRealMeshes, BoxLoadsAsA25mmCubeOnTheBed)
{
  REQUIRE_MESH("box.stl");
  const Mold mold = load_mold(path, {}, MachineProfile{});
  EXPECT_EQ(mold.faces.rows(), 12);
  EXPECT_EQ(mold.vertices_mm.rows(), 8);
  EXPECT_NEAR(mold.vertices_mm.col(2).minCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(mold.vertices_mm.col(2).maxCoeff(), 25.0, 1e-4);
  EXPECT_NEAR(mold.vertices_mm.col(0).minCoeff(), -12.5, 1e-4);
  EXPECT_NEAR(mold.vertices_mm.col(0).maxCoeff(), 12.5, 1e-4);
  EXPECT_NEAR(volume(mold), 25.0 * 25.0 * 25.0, 1.0);
  EXPECT_EQ(mold.closing_faces_begin, -1);
}

TEST(MoldRealMeshes, ConeAndCylinderAreClosedAndOutward)
{
  for (const char* name : {"cone.stl", "cylinder.stl"}) {
    REQUIRE_MESH(name);
    const Mold mold = load_mold(path, {}, MachineProfile{});
    EXPECT_EQ(mold.closing_faces_begin, -1) << name;
    EXPECT_GT(volume(mold), 0.0) << name;
    EXPECT_NEAR(mold.vertices_mm.col(2).maxCoeff(), 25.0, 0.01) << name;
    const MoldDistance distance(mold);
    EXPECT_LT(distance.nearest_on_mold(Eigen::Vector3d(0, 0, 5)).signed_distance_mm, 0.0) << name;
    EXPECT_GT(distance.nearest_on_mold(Eigen::Vector3d(0, 0, 30)).signed_distance_mm, 0.0) << name;
  }
}

TEST(MoldRealMeshes, ThreePeaksWithZUpCannotBeClosed)
{
  // The relief's base is the plane y = 7.16; with z up its boundary loop stands vertical.
  REQUIRE_MESH("three_peaks.off");
  const std::string error = load_error(path, {});
  EXPECT_EQ(error,
            path.string() + ": cannot close the open boundary: its outline seen from above overlaps itself");
}

TEST(MoldRealMeshes, ThreePeaksWithYUpIsClosedByExtrusion)
{
  REQUIRE_MESH("three_peaks.off");
  MoldLoadOptions options;
  options.up = 'y';
  const Mold mold = load_mold(path, options, MachineProfile{});
  ASSERT_GE(mold.closing_faces_begin, 0);
  EXPECT_LT(mold.closing_faces_begin, mold.faces.rows());
  EXPECT_GT(volume(mold), 0.0);
  bool noted = false;
  for (const auto& note : mold.notes) {
    noted = noted || note.find("extruding") != std::string::npos;
  }
  EXPECT_TRUE(noted);
}

TEST(MoldRealMeshes, NefertitiLoadsWithFitAndIsClosed)
{
  // 3.9 x 4.9 x 2.4 file units: too small to form as millimetres, so fit it.
  REQUIRE_MESH("nefertiti.off");
  MoldLoadOptions options;
  options.fit_mm = 60.0;
  const Mold mold = load_mold(path, options, MachineProfile{});
  const Eigen::Vector3d size = mold.vertices_mm.colwise().maxCoeff() - mold.vertices_mm.colwise().minCoeff();
  EXPECT_NEAR(std::max(size.x(), size.y()), 60.0, 1e-9);
  EXPECT_GE(mold.closing_faces_begin, 0);
  EXPECT_GT(volume(mold), 0.0);
  const MoldDistance distance(mold);
  EXPECT_LT(distance.nearest_on_mold(Eigen::Vector3d(0, 0, 0.1)).signed_distance_mm, 0.0);
}

TEST(MoldRealMeshes, ConeStlInCentimetresIsTooLarge)
{
  REQUIRE_MESH("cone.stl");
  MoldLoadOptions options;
  options.units = "cm";
  EXPECT_EQ(load_error(path, options), path.string() +
                                           ": footprint 282.0 x 282.0 mm is larger than the working area 110 "
                                           "x 110 mm (use --units or --fit-mm)");
}

TEST(MoldRealMeshes, SpiderIsRejectedAsSeveralPartsButItsTexturesResolve)
{
  // 18 separate parts (legs, eyes, teeth) that overlap: no single closed surface, so no inside/outside.
  REQUIRE_MESH("spider/spider.obj");
  MoldLoadOptions options;
  options.up = 'y';
  options.fit_mm = 80.0;
  EXPECT_EQ(load_error(path, options), path.string() +
                                           ": 18 separate parts (4 of them open); a mold must be one "
                                           "connected surface: merge the parts into one "
                                           "solid first");
  // The .mtl's Windows paths (map_Kd .\\SpiderTex.jpg) resolve next to the .mtl.
  const auto textures = model_texture_paths(path);
  std::vector<std::string> names;
  for (const auto& texture : textures) {
    EXPECT_TRUE(fs::exists(texture)) << texture;
    names.push_back(fs::path(texture).filename().string());
  }
  std::sort(names.begin(), names.end());
  // Material Brusttex (wal69ar_small.jpg) is defined but no face uses it.
  EXPECT_EQ(names, (std::vector<std::string>{"SpiderTex.jpg", "drkwood2.jpg", "engineflare1.jpg",
                                             "wal67ar_small.jpg"}));
}

TEST(MoldRealMeshes, NefertitiWithYUpCannotBeClosed)
{
  REQUIRE_MESH("nefertiti.off");
  MoldLoadOptions options;
  options.up = 'y';
  options.fit_mm = 60.0;
  EXPECT_EQ(load_error(path, options),
            path.string() + ": cannot close the open boundary: its outline seen from above overlaps itself");
}
