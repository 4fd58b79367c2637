// The real meshes in ../shared/data/meshes plan, or fail with a clear one-line error.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/plan.hpp"

#include "support/mold_test_meshes.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

struct Case {
  const char* file;
  PlanOptions options;  ///< units, fit_mm and up
  double min_attached;  ///< < 0: must fail with an InputError naming the file
};

PlanRequest request_for(const Case& c, const fs::path& out)
{
  PlanRequest r;
  r.model_path = test_meshes::shared_meshes_dir() / c.file;
  r.options = c.options;
  r.config_dir = fs::path(THERMOFORM_SOURCE_DIR) / "config";
  r.options.max_triangle_area_mm2 = 8.0;  // coarse: the point is that the pipeline copes, not accuracy
  r.out_dir = out;
  return r;
}

void check(const Case& c)
{
  const fs::path path = test_meshes::shared_meshes_dir() / c.file;
  SKIP_WITHOUT_SHARED_FILE(path);
  const test_meshes::TempDir dir;
  const fs::path out = dir.path() / "out";
  if (c.min_attached < 0.0) {
    try {
      (void)run_plan(request_for(c, out));
      ADD_FAILURE() << c.file << " planned but should have been rejected";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(path.string()), std::string::npos) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
    EXPECT_FALSE(fs::exists(out / "summary.json"));
    return;
  }
  const PlanReport report = run_plan(request_for(c, out));
  EXPECT_TRUE(fs::exists(out / "summary.json"));
  EXPECT_TRUE(fs::exists(out / "sheet_formed.ply"));
  EXPECT_GE(report.result.attached_fraction, c.min_attached) << c.file;
  EXPECT_GT(report.result.max_area_ratio, 1.0) << c.file;
  if (report.mold.closing_faces_begin >= 0) {
    EXPECT_FALSE(report.warnings.empty()) << "the closing extrusion must be reported";
  }
}

PlanOptions options(const char* units, double fit_mm, char up)
{
  PlanOptions o;
  o.units = units;
  if (fit_mm > 0.0) {
    o.fit_mm = fit_mm;
  }
  o.up = std::string(1, up);
  return o;
}

TEST(PlanRealMeshes, ConeStl)
{
  check({"cone.stl", options("mm", 0.0, 'z'), 0.9});
}

TEST(PlanRealMeshes, CylinderStl)
{
  // Vertical walls: the sheet bridges the concave corner at the base.
  check({"cylinder.stl", options("mm", 0.0, 'z'), 0.8});
}

TEST(PlanRealMeshes, BoxStl)
{
  check({"box.stl", options("mm", 0.0, 'z'), 0.8});
}

TEST(PlanRealMeshes, ThreePeaksYUpClosedByExtrusion)
{
  check({"three_peaks.off", options("mm", 60.0, 'y'), 0.8});
}

TEST(PlanRealMeshes, NefertitiFittedTo60mm)
{
  check({"nefertiti.off", options("mm", 60.0, 'z'), 0.8});
}

TEST(PlanRealMeshes, SpiderIsRejectedClearly)
{
  check({"spider/spider.obj", options("mm", 80.0, 'y'), -1.0});
}

TEST(PlanRealMeshes, ConeInCentimetresIsTooLarge)
{
  check({"cone.stl", options("cm", 0.0, 'z'), -1.0});
}

}  // namespace
}  // namespace thermoform::sim
