// thermoformctl's exit codes and one-line errors against a real thermoformd.
#include <algorithm>

#include <gtest/gtest.h>

#include "support/machine_rig.hpp"

using namespace thermoform::daemon_core::testing;

TEST(Thermoformctl, RefusesWithoutASocketNamingThePath)
{
  MachineRig rig("ctl_nosocket", 2.0, 1.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoformd or thermoformctl is not built in " THERMOFORM_BINARY_DIR
                    " (build the default target first)";
  }
  auto [code, out] = rig.ctl("status");
  EXPECT_EQ(code, 3);
  EXPECT_NE(out.find(rig.socket().string()), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << "one line: " << out;
}

TEST(Thermoformctl, DaemonErrorsAreOneLineWithExitOne)
{
  MachineRig rig("ctl_errors", 2.0, 1.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoformd or thermoformctl is not built in " THERMOFORM_BINARY_DIR
                    " (build the default target first)";
  }
  ASSERT_TRUE(rig.start_mockdev());
  ASSERT_TRUE(rig.start_daemon());
  auto [code, out] = rig.ctl("show j99");
  EXPECT_EQ(code, 1);
  EXPECT_EQ(out, "thermoformctl: no job j99\n");
  std::ofstream(rig.dir / "bad.json") << R"({"model": "x.stl", "material": 5, "machine": "paper-former"})";
  std::tie(code, out) = rig.ctl("submit " + (rig.dir / "bad.json").string());
  EXPECT_EQ(code, 1);
  EXPECT_EQ(out, "thermoformctl: job.material: expected a string, got number\n");
  std::tie(code, out) = rig.ctl("submit " + (rig.dir / "missing.json").string());
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("missing.json: no such file"), std::string::npos) << out;
  std::tie(code, out) = rig.ctl("reset");
  EXPECT_EQ(code, 0) << out;
  auto status = rig.ctl_json("status");
  EXPECT_EQ(status["faulted"], false) << status.dump();
  EXPECT_EQ(status["inputs"]["connected"], true) << status.dump();
}
