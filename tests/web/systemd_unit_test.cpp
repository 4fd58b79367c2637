// thermoform-web.service passes systemd's checks like thermoformd's unit: exposure <= 2.0, a clean verify,
// and its sysusers entry makes its own account a member of the socket's group.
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

const std::string unit = THERMOFORM_SOURCE_DIR "/systemd/thermoform-web.service";

}  // namespace

TEST(WebUnit, SecurityExposureIsAtMostTwo)
{
  if (run("command -v systemd-analyze").status != 0) {
    GTEST_SKIP() << "systemd-analyze is not installed";
  }
  auto out = run("systemd-analyze security --offline=true " + unit);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out.text, m, std::regex(R"(Overall exposure level for \S+: ([0-9.]+))")))
      << out.text;
  EXPECT_LE(std::stod(m[1]), 2.0) << out.text;
}

TEST(WebUnit, VerifiesCleanInATemporaryRoot)
{
  if (run("command -v systemd-analyze").status != 0) {
    GTEST_SKIP() << "systemd-analyze is not installed";
  }
  const fs::path binary = THERMOFORM_BINARY_DIR "/web/thermoform-web";
  if (!fs::exists(binary) || !fs::is_directory("/usr/lib/systemd/system")) {
    GTEST_SKIP() << "needs the built thermoform-web and /usr/lib/systemd/system";
  }
  const fs::path root = fs::temp_directory_path() / ("tf_web_unit_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "usr/local/bin");
  fs::create_directories(root / "etc/systemd/system");
  fs::create_directories(root / "usr/lib/systemd");
  fs::copy_file(binary, root / "usr/local/bin/thermoform-web");
  fs::copy(unit, root / "etc/systemd/system/thermoform-web.service");
  ASSERT_EQ(run("cp -a /usr/lib/systemd/system " + (root / "usr/lib/systemd/").string()).status, 0);
  auto out = run("systemd-analyze verify --root=" + root.string() + " thermoform-web.service");
  fs::remove_all(root);
  if (out.text.find("Failed to connect") != std::string::npos ||
      out.text.find("Failed to initialize manager") != std::string::npos) {
    GTEST_SKIP() << "systemd-analyze verify cannot run in this container: " << out.text;
  }
  EXPECT_EQ(out.status, 0) << out.text;
  // thermoformd.service is named in After=/Wants= but not installed in this root.
  const std::regex only_missing_daemon(R"(^(.*thermoformd\.service.*\n)*$)");
  EXPECT_TRUE(std::regex_match(out.text, only_missing_daemon)) << out.text;
}

TEST(WebUnit, SysusersPutsItsOwnAccountInTheSocketsGroup)
{
  if (run("command -v systemd-sysusers").status != 0) {
    GTEST_SKIP() << "systemd-sysusers is not installed";
  }
  const fs::path root = fs::temp_directory_path() / ("tf_web_sysusers_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "etc");
  auto out = run("systemd-sysusers --root=" + root.string() +
                 " " THERMOFORM_SOURCE_DIR "/systemd/thermoform.sysusers " THERMOFORM_SOURCE_DIR
                 "/systemd/thermoform-web.sysusers");
  ASSERT_EQ(out.status, 0) << out.text;
  auto passwd = run("cat " + (root / "etc/passwd").string());
  auto group = run("cat " + (root / "etc/group").string());
  fs::remove_all(root);
  EXPECT_TRUE(std::regex_search(passwd.text, std::regex(R"((^|\n)thermoform-web:x:[0-9]+:[0-9]+:)")))
      << passwd.text;
  EXPECT_TRUE(
      std::regex_search(group.text, std::regex(R"((^|\n)thermoform:x:[0-9]+:(.*,)?thermoform-web(,|\n|$))")))
      << group.text;
  auto unit_text = run("cat " + unit);
  EXPECT_NE(unit_text.text.find("\nUser=thermoform-web\n"), std::string::npos);
  EXPECT_NE(unit_text.text.find("\nGroup=thermoform\n"), std::string::npos);
}
