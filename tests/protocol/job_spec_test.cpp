#include "thermoform/protocol/job_spec.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "thermoform/protocol/jsonrpc.hpp"

using namespace thermoform::protocol;
namespace fs = std::filesystem;

namespace {
Json good_job()
{
  return Json{{"name", "bunny"},
              {"model", "models/bunny.stl"},
              {"texture", "tex.png"},
              {"material", "pvc-0.2mm"},
              {"machine", "mayku"},
              {"plan", {{"grid_mm", 1.5}}},
              {"vents_file", "my-vents.json"}};
}

std::string message_of(const Json& job)
{
  try {
    (void)parse_job_spec(job);
  } catch (const RpcError& e) {
    EXPECT_EQ(e.code(), ErrorCode::invalid_job);
    return e.what();
  }
  return "(accepted)";
}
}  // namespace

TEST(JobSpec, ParsesAndRoundTrips)
{
  auto spec = parse_job_spec(good_job());
  EXPECT_EQ(spec.model, "models/bunny.stl");
  EXPECT_EQ(spec.material, "pvc-0.2mm");
  EXPECT_DOUBLE_EQ(spec.plan["grid_mm"].get<double>(), 1.5);
  EXPECT_EQ(spec.vents_file, "my-vents.json");
  auto again = parse_job_spec(to_json(spec));
  EXPECT_EQ(to_json(again), to_json(spec));
}

TEST(JobSpec, ErrorsNameTheField)
{
  auto j = good_job();
  j.erase("model");
  EXPECT_EQ(message_of(j), "job.model: missing");
  j = good_job();
  j["material"] = 3;
  EXPECT_EQ(message_of(j), "job.material: expected a string, got number");
  j = good_job();
  j["colour"] = "red";
  EXPECT_EQ(message_of(j), "job.colour: unknown key");
  j = good_job();
  j["machine"] = "../../etc/passwd";
  EXPECT_NE(message_of(j).find("job.machine"), std::string::npos);
  j = good_job();
  j["plan"] = Json{{"grid_mm", Json::array()}};
  EXPECT_NE(message_of(j).find("job.plan.grid_mm"), std::string::npos);
  EXPECT_EQ(message_of(Json::array()), "job: expected an object, got array");
}

TEST(JobSpec, PathsResolveAgainstBaseAndMustStayInsideRoots)
{
  const fs::path root = fs::temp_directory_path() / ("tf_jobspec_" + std::to_string(::getpid()));
  fs::create_directories(root / "jobs");
  fs::create_directories(root / "models");
  std::ofstream(root / "models" / "m.stl") << "solid\n";
  auto spec = parse_job_spec(Json{{"model", "../models/m.stl"}, {"material", "pvc"}, {"machine", "m"}});
  auto resolved = resolve_job_paths(spec, root / "jobs", {root});
  EXPECT_EQ(fs::path(resolved.model), fs::canonical(root / "models" / "m.stl"));

  auto escaping =
      parse_job_spec(Json{{"model", "../../../etc/passwd"}, {"material", "pvc"}, {"machine", "m"}});
  try {
    (void)resolve_job_paths(escaping, root / "jobs", {root});
    FAIL() << "escaped the root";
  } catch (const RpcError& e) {
    EXPECT_NE(std::string(e.what()).find("job.model"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside the allowed roots"), std::string::npos) << e.what();
  }

  // The user's vent file resolves and is confined like the model.
  auto with_vents = parse_job_spec(
      Json{{"model", "../models/m.stl"}, {"vents_file", "v.json"}, {"material", "pvc"}, {"machine", "m"}});
  EXPECT_EQ(fs::path(resolve_job_paths(with_vents, root / "jobs", {root}).vents_file),
            root / "jobs" / "v.json");
  with_vents.vents_file = "/etc/vents.json";
  try {
    (void)resolve_job_paths(with_vents, root / "jobs", {root});
    FAIL() << "the vent file escaped the root";
  } catch (const RpcError& e) {
    EXPECT_NE(std::string(e.what()).find("job.vents_file"), std::string::npos) << e.what();
  }

  // A symlink inside the root pointing outside is caught too.
  fs::create_symlink("/etc", root / "models" / "link");
  auto via_link = parse_job_spec(Json{{"model", "link/passwd"}, {"material", "pvc"}, {"machine", "m"}});
  EXPECT_THROW((void)resolve_job_paths(via_link, root / "models", {root}), RpcError);
  // A sibling directory sharing the root's prefix is not inside it.
  auto sibling =
      parse_job_spec(Json{{"model", (root.string() + "x/m.stl")}, {"material", "pvc"}, {"machine", "m"}});
  EXPECT_THROW((void)resolve_job_paths(sibling, root, {root}), RpcError);
  fs::remove_all(root);
}
