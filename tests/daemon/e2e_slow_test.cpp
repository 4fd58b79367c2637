// The real recipe (heat_seconds 300) in real time against mockdev. Self-contained: ~6 minutes.
#include <gtest/gtest.h>

#include "support/machine_rig.hpp"

using namespace thermoform::daemon_core::testing;
using namespace std::chrono_literals;

TEST(EndToEndSlow, TheFullThreeHundredSecondRecipeInRealTime)
{
  MachineRig rig("slow300", 300.0, 30.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoform-mockdev, thermoformd or thermoformctl not built";
  }
  ASSERT_TRUE(rig.start_mockdev());
  ASSERT_TRUE(rig.start_daemon());
  auto [code, id] = rig.ctl("submit " + (rig.dir / "job.json").string());
  ASSERT_EQ(code, 0) << id;
  id.erase(id.find_last_not_of('\n') + 1);
  ASSERT_EQ(rig.watch_until(id, "planned").first, 0);
  ASSERT_EQ(rig.ctl("form " + id).first, 0);
  ASSERT_EQ(rig.ctl("confirm " + id + " sheet_loaded").first, 0);
  ASSERT_TRUE(rig.wait_step("await_removal", 400s)) << slurp(rig.dir / "thermoformd.log");
  ASSERT_EQ(rig.ctl("confirm " + id + " removed").first, 0);
  EXPECT_EQ(rig.ctl_json("show " + id)["state"], "done");
  std::optional<double> on, off;
  for (const auto& e : rig.events()) {
    if (e["kind"] == "output" && e["name"] == "heater") {
      (e["value"] != 0 ? on : off) = e["t_ms"].get<double>();
    }
  }
  ASSERT_TRUE(on && off);
  EXPECT_NEAR(*off - *on, 300000.0, 50.0);
}
