#include "thermoform/daemon_core/config.hpp"

#include <unistd.h>

#include <fstream>

#include <gtest/gtest.h>

#include "thermoform/protocol/job_spec.hpp"

using namespace thermoform::daemon_core;
using nlohmann::json;

namespace {
std::string error_of(const json& doc)
{
  try {
    (void)parse_config(doc, "thermoformd.json", "/etc/thermoform");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(accepted)";
}
}  // namespace

TEST(DaemonConfig, TheShippedConfigLoads)
{
  auto config = load_config(THERMOFORM_SOURCE_DIR "/config/thermoformd.json");
  EXPECT_EQ(config.socket.path, "/run/thermoform/thermoformd.sock");
  EXPECT_EQ(config.socket.mode, 0660U);
  EXPECT_EQ(config.socket.group, "thermoform");
  EXPECT_EQ(config.time_scale, 1.0) << "the shipped config runs the recipe in real time";
  EXPECT_FALSE(config.allowed_roots.empty());
  EXPECT_EQ(config.planning_nice, 10) << "planning runs below the clients of a daemon at Nice=-10";
}

TEST(DaemonConfig, RejectsUnknownKeysAndBadValuesNamingThem)
{
  EXPECT_EQ(error_of({{"sockett", json::object()}}), "thermoformd.json: sockett: unknown key");
  EXPECT_EQ(error_of({{"socket", {{"pth", "/x"}}}}), "thermoformd.json: socket.pth: unknown key");
  EXPECT_EQ(error_of({{"socket", {{"mode", "999"}}}}),
            "thermoformd.json: socket.mode: expected an octal string like \"0660\", got \"999\"");
  EXPECT_EQ(error_of({{"scan_period_ms", "fast"}}),
            "thermoformd.json: scan_period_ms: expected a number, got string");
  EXPECT_EQ(error_of({{"time_scale", 0.5}}), "thermoformd.json: time_scale: 0.5 is outside [1, 1000]");
  EXPECT_EQ(error_of({{"clip", {{"down_max_mm", 3}}}}), "thermoformd.json: clip.down_max_mm: unknown key");
  EXPECT_EQ(
      error_of({{"log_level", "loud"}}),
      "thermoformd.json: log_level: \"loud\" is not one of trace, debug, info, warn, error, critical, off");
  EXPECT_EQ(error_of({{"allowed_roots", {"/srv", 3}}}),
            "thermoformd.json: allowed_roots[1]: expected a string, got number");
  EXPECT_EQ(error_of({{"planning_nice", 20}}), "thermoformd.json: planning_nice: 20 is outside [-20, 19]");
  EXPECT_EQ(error_of(json::array()), "thermoformd.json: expected an object, got array");
}

TEST(DaemonConfig, RelativePathsResolveAgainstTheFilesDirectory)
{
  auto config =
      parse_config({{"state_dir", "state"}, {"device", "devices/mock.json"}}, "x", "/etc/thermoform");
  EXPECT_EQ(config.state_dir, "/etc/thermoform/state");
  EXPECT_EQ(config.device, "/etc/thermoform/devices/mock.json");
}

TEST(DaemonConfig, AMissingFileNamesIt)
{
  try {
    (void)load_config("/nonexistent/thermoformd.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/thermoformd.json"), std::string::npos);
  }
}

TEST(DaemonConfig, ASyntaxErrorOrAKeyWrittenTwiceNamesTheFileAndWhere)
{
  const auto path =
      std::filesystem::temp_directory_path() / ("tf_config_" + std::to_string(::getpid()) + ".json");
  std::ofstream(path) << "{\n  \"time_scale\": 2,\n  \"time_scale\": 3\n}\n";
  try {
    (void)load_config(path);
    FAIL() << "a key written twice was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), path.string() + ": time_scale: appears twice");
  }
  std::ofstream(path) << "{\n  \"time_scale\": 2,\n}\n";
  try {
    (void)load_config(path);
    FAIL() << "a trailing comma was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_TRUE(std::string(e.what()).starts_with(path.string() + ": line 3, column 1: not valid JSON"))
        << e.what();
  }
  std::filesystem::remove(path);
}

TEST(ExampleJob, TheShippedJobFileIsValidAndItsFilesExist)
{
  const std::filesystem::path jobs = THERMOFORM_SOURCE_DIR "/config/jobs";
  auto spec = thermoform::protocol::parse_job_spec(json::parse(std::ifstream(jobs / "example.json")));
  auto resolved = thermoform::protocol::resolve_job_paths(spec, jobs, {THERMOFORM_SOURCE_DIR "/config"});
  EXPECT_TRUE(std::filesystem::is_regular_file(resolved.model)) << resolved.model;
  EXPECT_TRUE(std::filesystem::is_regular_file(resolved.texture)) << resolved.texture;
  EXPECT_TRUE(std::filesystem::is_regular_file(
      std::filesystem::path(THERMOFORM_SOURCE_DIR "/config/materials") / (spec.material + ".json")));
}
