// Benchmark: a click on the page's E-STOP while heating -> heater off at the device (thermoform-mockdev's
// record, steady clock). Goal p99 < 100 ms. The click time is taken before the DevTools command is sent,
// so the figure includes the DevTools hop: an upper bound on the operator's click to heater off.
#include <algorithm>

#include <gtest/gtest.h>

#include "support/chromium.hpp"
#include "support/web_rig.hpp"

using thermoform::daemon_core::testing::MachineRig;
using thermoform::daemon_core::testing::slurp;
using namespace thermoform::web::testing;
using namespace std::chrono_literals;

namespace {

double steady_ms()
{
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// The device's first heater-off event at or after t_ms, or nullopt.
std::optional<double> heater_off_after(const MachineRig& rig, double t_ms)
{
  for (const auto& e : rig.events()) {
    if (e["kind"] == "output" && e["name"] == "heater" && e["value"] == 0 &&
        e["t_ms"].get<double>() >= t_ms) {
      return e["t_ms"].get<double>();
    }
  }
  return std::nullopt;
}

}  // namespace

TEST(EstopBench, ClickOnThePageToHeaterOffAtTheDevice)
{
  constexpr int runs = 20;
  MachineRig rig("estop_bench", 30.0, 1.0);
  if (!rig.binaries_exist() || chromium_binary().empty()) {
    GTEST_SKIP() << "needs thermoform-mockdev, thermoformd, thermoformctl and chromium";
  }
  ASSERT_TRUE(rig.start_mockdev()) << slurp(rig.dir / "mockdev.log");
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
  // A (coarse) plan per run: each e-stop fails its job, and forming needs a planned one.
  std::vector<std::string> ids;
  for (int i = 0; i < runs; ++i) {
    auto [code, id] = rig.ctl("submit " + (rig.dir / "job.json").string());
    ASSERT_EQ(code, 0) << id;
    ids.push_back(id.substr(0, id.find_last_not_of('\n') + 1));
  }
  WebProcess web(rig.dir, rig.socket(), rig.dir / "uploads");
  Chromium browser(rig.dir);
  browser.open(web.url);
  ASSERT_TRUE(browser.wait_for("document.getElementById('link').classList.contains('up')", 20s));

  std::vector<double> latencies;
  for (const auto& id : ids) {
    ASSERT_EQ(rig.watch_until(id, "planned").first, 0);
    ASSERT_EQ(rig.ctl("form " + id).first, 0);
    ASSERT_EQ(rig.ctl("confirm " + id + " sheet_loaded").first, 0);
    // Heating at the device: the coil is on in the device's own read-back.
    const auto until = std::chrono::steady_clock::now() + 10s;
    while (rig.ctl_json("status")["inputs"]["heater_on"] != true &&
           std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(10ms);
    }
    ASSERT_EQ(rig.ctl_json("status")["inputs"]["heater_on"], true);
    const double clicked = steady_ms();
    browser.eval("document.getElementById('estop').click()");
    std::optional<double> off;
    for (int i = 0; i < 200 && !off; ++i) {
      off = heater_off_after(rig, clicked);
      std::this_thread::sleep_for(5ms);
    }
    ASSERT_TRUE(off) << "heater stayed on after the click";
    latencies.push_back(*off - clicked);
    ASSERT_TRUE(browser.wait_for("!document.getElementById('fault').hidden", 5s));
    auto [rcode, rout] = rig.ctl("reset");
    ASSERT_EQ(rcode, 0) << rout;
  }
  std::sort(latencies.begin(), latencies.end());
  const auto at = [&](double q) {
    return latencies[static_cast<std::size_t>(q * (latencies.size() - 1) + 0.5)];
  };
  std::cout << "e-stop click -> heater off at the device, " << runs << " runs: p50 " << at(0.5) << " ms, p99 "
            << at(0.99) << " ms, max " << latencies.back() << " ms\n";
  EXPECT_LT(at(0.99), 100.0);
}
