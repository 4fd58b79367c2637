// The service unit passes systemd's own checks: security exposure <= 2.0 and a clean verify.
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "shared/run_command.hpp"

namespace fs = std::filesystem;

namespace {

using Output = thermoform::testing::CommandOutput;

Output run(const std::string& command)
{
  return thermoform::testing::run_command(command);
}

const std::string unit = THERMOFORM_SOURCE_DIR "/systemd/thermoformd.service";

bool have_systemd_analyze()
{
  return run("command -v systemd-analyze").status == 0;
}

}  // namespace

TEST(SystemdUnit, SecurityExposureIsAtMostTwo)
{
  if (!have_systemd_analyze()) {
    GTEST_SKIP() << "systemd-analyze is not installed";
  }
  auto out = run("systemd-analyze security --offline=true " + unit);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out.text, m, std::regex(R"(Overall exposure level for \S+: ([0-9.]+))")))
      << out.text;
  EXPECT_LE(std::stod(m[1]), 2.0) << out.text;
}

TEST(SystemdUnit, VerifiesCleanInATemporaryRoot)
{
  if (!have_systemd_analyze()) {
    GTEST_SKIP() << "systemd-analyze is not installed";
  }
  // verify checks that ExecStart exists: give it a root where the installed path exists,
  // with the distribution's units (sysinit.target, ...) beside ours.
  const fs::path root = fs::temp_directory_path() / ("tf_unit_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "usr/local/bin");
  fs::create_directories(root / "etc/systemd/system");
  fs::create_directories(root / "usr/lib/systemd");
  const fs::path binary = THERMOFORM_BINARY_DIR "/daemon/thermoformd";
  if (!fs::exists(binary) || !fs::is_directory("/usr/lib/systemd/system")) {
    fs::remove_all(root);
    GTEST_SKIP() << "needs the built thermoformd and /usr/lib/systemd/system";
  }
  fs::copy_file(binary, root / "usr/local/bin/thermoformd");
  fs::copy(unit, root / "etc/systemd/system/thermoformd.service");
  ASSERT_EQ(run("cp -a /usr/lib/systemd/system " + (root / "usr/lib/systemd/").string()).status, 0);
  auto out = run("systemd-analyze verify --root=" + root.string() + " thermoformd.service");
  fs::remove_all(root);
  if (out.text.find("Failed to connect") != std::string::npos ||
      out.text.find("Failed to initialize manager") != std::string::npos) {
    GTEST_SKIP() << "systemd-analyze verify cannot run in this container: " << out.text;
  }
  EXPECT_EQ(out.status, 0) << out.text;
  EXPECT_EQ(out.text, "") << "verify should print nothing for a clean unit";
}

TEST(SystemdUnit, SysusersFileCreatesTheAccountTheUnitRunsAs)
{
  if (run("command -v systemd-sysusers").status != 0) {
    GTEST_SKIP() << "systemd-sysusers is not installed";
  }
  const fs::path root = fs::temp_directory_path() / ("tf_sysusers_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "etc");
  auto out = run("systemd-sysusers --root=" + root.string() +
                 " " THERMOFORM_SOURCE_DIR "/systemd/thermoform.sysusers");
  ASSERT_EQ(out.status, 0) << out.text;
  auto passwd = run("cat " + (root / "etc/passwd").string());
  auto group = run("cat " + (root / "etc/group").string());
  fs::remove_all(root);
  EXPECT_TRUE(std::regex_search(passwd.text, std::regex(R"((^|\n)thermoform:x:[0-9]+:[0-9]+:)")))
      << passwd.text;
  EXPECT_TRUE(std::regex_search(group.text, std::regex(R"((^|\n)thermoform:x:[0-9]+:)"))) << group.text;
  // The unit must name exactly this account.
  auto unit_text = run("cat " + unit);
  EXPECT_NE(unit_text.text.find("\nUser=thermoform\n"), std::string::npos);
  EXPECT_NE(unit_text.text.find("\nGroup=thermoform\n"), std::string::npos);
}
