// 64 browsers on /ws while a job forms: each receives every notification a direct socket client receives,
// in the same order, and how late the last one arrives says whether any client held the others up.
#include <atomic>
#include <thread>

#include <gtest/gtest.h>

#include "thermoform/daemon_core/rpc_client.hpp"

#include "support/chromium.hpp"
#include "support/web_rig.hpp"

using thermoform::daemon_core::RpcClient;
using thermoform::daemon_core::testing::MachineRig;
using thermoform::daemon_core::testing::slurp;
using namespace thermoform::web::testing;
using namespace std::chrono_literals;

TEST(Fanout, SixtyFourBrowsersReceiveEveryNotificationWhileAJobForms)
{
  MachineRig rig("fanout", 2.0, 1.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "needs thermoform-mockdev, thermoformd and thermoformctl";
  }
  ASSERT_TRUE(rig.start_mockdev()) << slurp(rig.dir / "mockdev.log");
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
  // The rig's job.json has a coarse plan: this test is about the notifications, not the pattern.
  auto [code, id] = rig.ctl("submit " + (rig.dir / "job.json").string());
  ASSERT_EQ(code, 0) << id;
  id.erase(id.find_last_not_of('\n') + 1);
  ASSERT_EQ(rig.watch_until(id, "planned").first, 0);

  WebProcess web(rig.dir, rig.socket(), rig.dir / "uploads");
  constexpr int clients = 64;
  const std::string origin = "http://127.0.0.1:" + std::to_string(web.port);
  std::vector<std::unique_ptr<WsClient>> browsers;
  for (int i = 0; i < clients; ++i) {
    // A job can go quiet for seconds (the operator moving the clip): a long receive timeout.
    browsers.push_back(
        std::make_unique<WsClient>(web.port, origin, std::map<std::string, std::string>{}, 0, 60));
    ASSERT_TRUE(browsers.back()->connected()) << i;
    auto hello = browsers.back()->next();
    ASSERT_TRUE(hello && (*hello)["params"]["connected"] == true) << i;
    browsers.back()->send(R"({"jsonrpc":"2.0","id":1,"method":"events.subscribe","params":{}})");
    auto subscribed = browsers.back()->next();
    ASSERT_TRUE(subscribed && subscribed->contains("result")) << i;
  }
  RpcClient direct(rig.socket());
  direct.call("events.subscribe");

  // Every browser reads on its own thread until the job's done notification.
  std::vector<std::vector<nlohmann::json>> received(clients);
  std::vector<double> done_at(clients, 0.0);
  std::vector<std::thread> readers;
  for (int i = 0; i < clients; ++i) {
    readers.emplace_back([&, i] {
      for (;;) {
        auto m = browsers[i]->next();
        if (!m) {
          return;
        }
        received[i].push_back(*m);
        if ((*m)["method"] == "job.state" && (*m)["params"]["state"] == "done") {
          done_at[i] =
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch())
                  .count();
          return;
        }
      }
    });
  }
  ASSERT_EQ(rig.ctl("form " + id).first, 0);
  ASSERT_EQ(rig.ctl("confirm " + id + " sheet_loaded").first, 0);
  ASSERT_TRUE(rig.wait_step("await_removal", 60s));
  ASSERT_EQ(rig.ctl("confirm " + id + " removed").first, 0);
  std::vector<nlohmann::json> reference;
  for (;;) {
    auto n = direct.next_notification(10s);
    ASSERT_TRUE(n) << "the direct client saw no done notification";
    reference.push_back(nlohmann::json{{"jsonrpc", "2.0"}, {"method", n->method}, {"params", n->params}});
    if (n->method == "job.state" && n->params["state"] == "done") {
      break;
    }
  }
  for (auto& t : readers) {
    t.join();
  }
  ASSERT_GT(reference.size(), 10U);
  const auto tail = [](const std::string& text) {
    return text.substr(text.size() > 2000 ? text.size() - 2000 : 0);
  };
  const double first_done = *std::min_element(done_at.begin(), done_at.end());
  const double last_done = *std::max_element(done_at.begin(), done_at.end());
  for (int i = 0; i < clients; ++i) {
    ASSERT_EQ(received[i].size(), reference.size())
        << "browser " << i << " lost or gained notifications; its stream ended with \""
        << browsers[i]->read_error() << "\" after "
        << (received[i].empty() ? std::string("nothing") : received[i].back().dump())
        << "\nthermoform-web.log ends: " << tail(slurp(rig.dir / "thermoform-web.log"))
        << "\nthermoformd.log ends: " << tail(slurp(rig.dir / "thermoformd.log"));
    for (std::size_t k = 0; k < reference.size(); ++k) {
      ASSERT_EQ(received[i][k], reference[k]) << "browser " << i << ", notification " << k;
    }
  }
  EXPECT_GT(first_done, 0.0);
  std::cout << "fan-out: " << clients << " browsers, " << reference.size()
            << " notifications each, done seen by all within " << (last_done - first_done) << " ms\n";
  EXPECT_LT(last_done - first_done, 500.0) << "no browser is held up by the others";
}
