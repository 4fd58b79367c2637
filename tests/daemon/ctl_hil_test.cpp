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

TEST(Thermoformctl, ProfilesListsTheDaemonsMaterialsAndMachinesAndStatusTheSheetTemperature)
{
  MachineRig rig("ctl_profiles", 2.0, 1.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoformd or thermoformctl is not built in " THERMOFORM_BINARY_DIR;
  }
  ASSERT_TRUE(rig.start_mockdev());
  ASSERT_TRUE(rig.start_daemon());
  auto [code, out] = rig.ctl("profiles");
  EXPECT_EQ(code, 0) << out;
  // The rig's profiles directory holds only test-fast (heat 2 s) and paper-former, not the shipped pe-1mm.
  EXPECT_NE(out.find("test-fast        1.00 mm sheet, heat 2 s, transfer <= 20 s, vacuum 1 s"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("paper-former     working area 110 x 110 mm, sheet 130 x 130 mm"), std::string::npos)
      << out;
  EXPECT_EQ(out.find("pe-1mm"), std::string::npos) << out;
  auto list = rig.ctl_json("profiles");
  ASSERT_EQ(list["materials"].size(), 1U) << list.dump();
  EXPECT_EQ(list["materials"][0]["heat_seconds"], 2.0);
  EXPECT_EQ(list["problems"].size(), 0U);

  // mockdev's sheet sensor reads 20.0 C at rest (input register 3).
  nlohmann::json status;
  for (int i = 0; i < 100 && !status.is_object(); ++i) {
    status = rig.ctl_json("status");
    if (!status.is_object() || !status["inputs"]["connected"].get<bool>()) {
      status = nullptr;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  ASSERT_TRUE(status.is_object());
  EXPECT_NEAR(status["inputs"]["sheet_temperature_c"].get<double>(), 20.0, 0.05) << status.dump();
  std::tie(code, out) = rig.ctl("status");
  EXPECT_NE(out.find("sheet:   20.0 C"), std::string::npos) << out;
}
