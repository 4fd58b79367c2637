// thermoform-web in-process against a fake thermoformd: messages both ways, auth, origin, downloads,
// uploads and the per-browser queue limit.
#include <chrono>
#include <fstream>

#include <gtest/gtest.h>

#include "thermoform/web/access.hpp"

#include "support/web_rig.hpp"

using namespace thermoform::web::testing;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

std::string test_name()
{
  return ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

/// Waits until pred() holds (polled), up to 5 s.
template <typename P>
bool eventually(P pred)
{
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) {
      return true;
    }
    std::this_thread::sleep_for(5ms);
  }
  return false;
}

}  // namespace

TEST(Bridge, RequestsReachTheDaemonAndRepliesKeepTheirIds)
{
  WebRig rig(test_name());
  rig.start();
  WsClient ws(rig.server->port(), rig.origin());
  ASSERT_TRUE(ws.connected());
  auto hello = ws.next();
  ASSERT_TRUE(hello);
  EXPECT_EQ((*hello)["method"], "web.daemon");
  EXPECT_EQ((*hello)["params"]["connected"], true);
  ws.send(R"({"jsonrpc":"2.0","id":"a-7","method":"machine.status","params":{"x":1}})");
  ws.send(R"({"jsonrpc":"2.0","id":8,"method":"job.list"})");
  auto first = ws.next();
  auto second = ws.next();
  ASSERT_TRUE(first && second);
  EXPECT_EQ((*first)["id"], "a-7");
  EXPECT_EQ((*first)["result"]["method"], "machine.status");
  EXPECT_EQ((*first)["result"]["params"]["x"], 1);
  EXPECT_EQ((*second)["id"], 8);
  EXPECT_EQ((*second)["result"]["method"], "job.list");
}

TEST(Bridge, AMessageWithLineBreaksIsSentAsOneLine)
{
  WebRig rig(test_name());
  rig.start();
  WsClient ws(rig.server->port(), rig.origin());
  ws.send("{\"jsonrpc\":\"2.0\",\n \"id\":1,\r\n \"method\":\"server.info\"}");
  auto reply = ws.next_from_daemon();
  ASSERT_TRUE(reply);
  EXPECT_EQ((*reply)["id"], 1);
  EXPECT_EQ((*reply)["result"]["method"], "server.info");
  ws.send("{\"broken\n");
  auto error = ws.next_from_daemon();
  ASSERT_TRUE(error);
  EXPECT_EQ((*error)["error"]["code"], -32700);
}

TEST(Bridge, DaemonNotificationsReachEveryBrowserEachOverItsOwnConnection)
{
  WebRig rig(test_name());
  rig.start();
  WsClient a(rig.server->port(), rig.origin());
  WsClient b(rig.server->port(), rig.origin());
  ASSERT_TRUE(a.next() && b.next());  // web.daemon connected
  ASSERT_TRUE(eventually([&] { return rig.daemon->accepted.load() == 2; }));
  rig.daemon->broadcast("machine.state", {{"step", "heating"}});
  for (auto* ws : {&a, &b}) {
    auto note = ws->next();
    ASSERT_TRUE(note);
    EXPECT_EQ((*note)["method"], "machine.state");
    EXPECT_EQ((*note)["params"]["step"], "heating");
    EXPECT_FALSE(note->contains("id"));
  }
}

TEST(Bridge, WithoutADaemonTheBrowserIsToldAndClosed)
{
  WebRig rig(test_name(), false);
  rig.start();
  WsClient ws(rig.server->port(), rig.origin());
  ASSERT_TRUE(ws.connected());
  auto notice = ws.next();
  ASSERT_TRUE(notice);
  EXPECT_EQ((*notice)["method"], "web.daemon");
  EXPECT_EQ((*notice)["params"]["connected"], false);
  EXPECT_FALSE(ws.next()) << "closed after the notice";
  EXPECT_TRUE(eventually([&] { return rig.on_loop([&] { return rig.server->clients(); }) == 0; }));
}

TEST(Bridge, TokenIsCheckedOnPagesApiAndUpgrade)
{
  WebRig rig(test_name());
  const std::string token = "0123456789abcdef0123456789abcdef";
  rig.options.token = token;
  rig.start();
  EXPECT_EQ(rig.request(http::verb::get, "/").result(), http::status::unauthorized);
  EXPECT_EQ(rig.request(http::verb::get, "/?token=wrong-wrong-wrong").result(), http::status::unauthorized);
  auto first = rig.request(http::verb::get, "/?token=" + token);
  EXPECT_EQ(first.result(), http::status::ok);
  EXPECT_NE(std::string(first[http::field::set_cookie]).find("thermoform_token=" + token), std::string::npos);
  EXPECT_NE(std::string(first[http::field::set_cookie]).find("HttpOnly"), std::string::npos);
  EXPECT_EQ(rig.request(http::verb::get, "/app.js", {{"Cookie", "thermoform_token=" + token}}).result(),
            http::status::ok);
  EXPECT_EQ(rig.request(http::verb::get, "/api/info", {{"Authorization", "Bearer " + token}}).result(),
            http::status::ok);
  EXPECT_EQ(rig.request(http::verb::get, "/api/jobs/j1/outputs/pattern_pdf").result(),
            http::status::unauthorized);

  EXPECT_EQ(rig.upgrade_status({{"Origin", rig.origin()}}), 401U);
  EXPECT_EQ(rig.upgrade_status({{"Origin", rig.origin()}, {"Cookie", "thermoform_token=x" + token}}), 401U);
  WsClient anonymous(rig.server->port(), rig.origin());
  EXPECT_FALSE(anonymous.connected());
  WsClient with_cookie(rig.server->port(), rig.origin(), {{"Cookie", "thermoform_token=" + token}});
  ASSERT_TRUE(with_cookie.connected());
  ASSERT_TRUE(with_cookie.next());
  EXPECT_TRUE(eventually([&] { return rig.daemon->accepted.load() == 1; }));
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(rig.daemon->accepted.load(), 1) << "the refused upgrades never reached the daemon";
}

TEST(Bridge, OriginIsCheckedOnUpgradeAndUploads)
{
  WebRig rig(test_name());
  rig.start();
  EXPECT_EQ(rig.upgrade_status({{"Origin", "http://evil.example"}}), 403U);
  EXPECT_EQ(rig.upgrade_status({}), 403U) << "no Origin";
  EXPECT_EQ(rig.upgrade_status({{"Origin", "null"}}), 403U);
  WsClient foreign(rig.server->port(), "http://evil.example");
  EXPECT_FALSE(foreign.connected());
  WsClient same(rig.server->port(), rig.origin());
  EXPECT_TRUE(same.connected());
  ASSERT_TRUE(same.next());
  EXPECT_TRUE(eventually([&] { return rig.daemon->accepted.load() == 1; }));
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(rig.daemon->accepted.load(), 1) << "the refused upgrades never reached the daemon";
  EXPECT_EQ(
      rig.request(http::verb::post, "/api/upload?name=a.stl", {{"Origin", "http://evil.example"}}, "solid")
          .result(),
      http::status::forbidden);
  EXPECT_EQ(rig.request(http::verb::post, "/api/upload?name=a.stl", {}, "solid").result(),
            http::status::forbidden);
  EXPECT_TRUE(fs::is_empty(rig.options.upload_dir));
}

TEST(Bridge, StaticFilesComeOnlyFromTheTable)
{
  WebRig rig(test_name());
  rig.start();
  auto index = rig.request(http::verb::get, "/");
  EXPECT_EQ(index.result(), http::status::ok);
  EXPECT_NE(index.body().find("dashboard"), std::string::npos);
  EXPECT_EQ(std::string(index[http::field::content_type]), "text/html; charset=utf-8");
  EXPECT_EQ(rig.request(http::verb::get, "/three/build/three.module.js").result(), http::status::ok);
  for (const char* target : {"/../d.sock", "/three/build/secret.txt", "/%2e%2e/page/index.html",
                             "/three/../page/index.html", "//etc/passwd", "/page/index.html"}) {
    EXPECT_EQ(rig.request(http::verb::get, target).result(), http::status::not_found) << target;
  }
  EXPECT_EQ(rig.request(http::verb::delete_, "/").result(), http::status::forbidden) << "no Origin";
  EXPECT_EQ(rig.request(http::verb::delete_, "/", {{"Origin", rig.origin()}}).result(),
            http::status::method_not_allowed);
}

TEST(Bridge, DownloadsServeOnlyTheOutputsTheDaemonLists)
{
  WebRig rig(test_name());
  std::ofstream(rig.dir / "pattern.pdf") << "%PDF-1.4 test";
  {
    std::lock_guard lock(rig.daemon->mutex);
    rig.daemon->jobs["j1"] = {{"id", "j1"},
                              {"outputs",
                               {{"pattern_pdf", (rig.dir / "pattern.pdf").string()},
                                {"vented_model", (rig.dir / "not-written.stl").string()}}}};
  }
  rig.start();
  auto pdf = rig.request(http::verb::get, "/api/jobs/j1/outputs/pattern_pdf");
  EXPECT_EQ(pdf.result(), http::status::ok);
  EXPECT_EQ(pdf.body(), "%PDF-1.4 test");
  EXPECT_EQ(std::string(pdf[http::field::content_type]), "application/pdf");
  EXPECT_EQ(rig.request(http::verb::get, "/api/jobs/j1/outputs/vented_model").result(),
            http::status::not_found);
  EXPECT_EQ(rig.request(http::verb::get, "/api/jobs/j1/outputs/summary").result(), http::status::not_found);
  EXPECT_EQ(rig.request(http::verb::get, "/api/jobs/j2/outputs/pattern_pdf").result(),
            http::status::not_found);
  EXPECT_EQ(rig.request(http::verb::get, "/api/jobs/j1/outputs/..").result(), http::status::not_found);
  EXPECT_EQ(rig.request(http::verb::get, "/api/jobs/j1/outputs/pattern_pdf/../../d.sock").result(),
            http::status::not_found);
  EXPECT_EQ(rig.request(http::verb::get, "/api/jobs/j1/pattern_pdf").result(), http::status::not_found);
}

TEST(Bridge, UploadsHaveSafeNamesALimitAndLandInTheUploadDirectory)
{
  WebRig rig(test_name());
  rig.options.max_upload_bytes = 1024;
  rig.start();
  const std::map<std::string, std::string> same_origin{{"Origin", rig.origin()}};
  auto ok =
      rig.request(http::verb::post, "/api/upload?name=part.stl", same_origin, "solid part\nendsolid part\n");
  ASSERT_EQ(ok.result(), http::status::created) << ok.body();
  const auto stored = fs::path(nlohmann::json::parse(ok.body())["path"].get<std::string>());
  EXPECT_EQ(stored.filename(), "part.stl");
  EXPECT_EQ(stored.parent_path().parent_path(), rig.options.upload_dir);
  std::ifstream in(stored);
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(content, "solid part\nendsolid part\n");

  auto second = rig.request(http::verb::post, "/api/upload?name=part.stl", same_origin, "solid other\n");
  ASSERT_EQ(second.result(), http::status::created);
  EXPECT_NE(nlohmann::json::parse(second.body())["path"], stored.string()) << "one folder per upload";

  EXPECT_EQ(
      rig.request(http::verb::post, "/api/upload?name=big.stl", same_origin, std::string(2048, 'x')).result(),
      http::status::payload_too_large);
  for (const char* name : {"..%2Fx.stl", "../x.stl", ".x.stl", "x.sh", ""}) {
    EXPECT_EQ(
        rig.request(http::verb::post, std::string("/api/upload?name=") + name, same_origin, "solid").result(),
        http::status::bad_request)
        << name;
  }
  std::size_t files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(rig.options.upload_dir)) {
    files += entry.is_regular_file() ? 1 : 0;
  }
  EXPECT_EQ(files, 2U) << "only the two accepted uploads, no temporaries";
}

TEST(Bridge, AnUploadJoinsAnEarlierFolderOnlyByItsGeneratedName)
{
  WebRig rig(test_name());
  rig.start();
  const std::map<std::string, std::string> same_origin{{"Origin", rig.origin()}};
  auto job = rig.request(http::verb::post, "/api/upload?name=job.json", same_origin, R"({"model":"m.stl"})");
  ASSERT_EQ(job.result(), http::status::created) << job.body();
  const auto folder = nlohmann::json::parse(job.body())["folder"].get<std::string>();
  auto model =
      rig.request(http::verb::post, "/api/upload?name=m.stl&folder=" + folder, same_origin, "solid m\n");
  ASSERT_EQ(model.result(), http::status::created) << model.body();
  EXPECT_EQ(fs::path(nlohmann::json::parse(model.body())["path"].get<std::string>()),
            rig.options.upload_dir / folder / "m.stl");
  fs::create_directories(rig.dir / "outside");
  fs::create_directory_symlink(rig.dir / "outside", rig.options.upload_dir / "upload-00000000000000ff");
  for (const std::string bad :
       {"..", "upload-00000000000000ee", "upload-00000000000000ff", "%2E%2E%2Foutside"}) {
    EXPECT_EQ(
        rig.request(http::verb::post, "/api/upload?name=m.stl&folder=" + bad, same_origin, "solid").result(),
        http::status::bad_request)
        << bad;
  }
  EXPECT_TRUE(fs::is_empty(rig.dir / "outside"));
}

TEST(Bridge, DeletingAnUploadAsksTheDaemonWhetherAJobUsesIt)
{
  WebRig rig(test_name());
  rig.start();
  const std::map<std::string, std::string> same_origin{{"Origin", rig.origin()}};
  auto up = [&] {
    auto r = rig.request(http::verb::post, "/api/upload?name=m.stl", same_origin, "solid m\n");
    return nlohmann::json::parse(r.body());
  };
  const auto used = up();
  const auto rejected = up();
  EXPECT_EQ(
      rig.request(http::verb::delete_, "/api/uploads/" + rejected["folder"].get<std::string>(), same_origin)
          .result(),
      http::status::conflict)
      << "an answer without a job list removes nothing";
  EXPECT_TRUE(fs::exists(rejected["path"].get<std::string>()));
  {
    std::lock_guard lock(rig.daemon->mutex);
    rig.daemon->job_list = Json{
        {"jobs",
         {{{"id", "j1"}, {"state", "planned"}, {"job", {{"model", used["path"]}}}, {"updated_unix_ms", 0}}}}};
  }
  EXPECT_EQ(rig.request(http::verb::delete_, "/api/uploads/" + used["folder"].get<std::string>(), same_origin)
                .result(),
            http::status::conflict);
  EXPECT_TRUE(fs::exists(used["path"].get<std::string>()));
  EXPECT_EQ(
      rig.request(http::verb::delete_, "/api/uploads/" + rejected["folder"].get<std::string>(), {}).result(),
      http::status::forbidden)
      << "a state-changing request needs the page's Origin";
  EXPECT_EQ(
      rig.request(http::verb::delete_, "/api/uploads/" + rejected["folder"].get<std::string>(), same_origin)
          .result(),
      http::status::ok);
  EXPECT_FALSE(fs::exists(rig.options.upload_dir / rejected["folder"].get<std::string>()));
  EXPECT_EQ(rig.request(http::verb::delete_, "/api/uploads/..", same_origin).result(),
            http::status::not_found);
}

TEST(Bridge, TheSweepRemovesUploadsWhoseTimeIsUpAndKeepsTheOthers)
{
  WebRig rig(test_name());
  rig.options.upload_sweep_period = std::chrono::milliseconds(50);
  rig.options.upload_retention =
      thermoform::web::UploadRetention{std::chrono::hours(1), std::chrono::seconds(0)};
  rig.start();
  const std::map<std::string, std::string> same_origin{{"Origin", rig.origin()}};
  auto up = [&] {
    return nlohmann::json::parse(
        rig.request(http::verb::post, "/api/upload?name=m.stl", same_origin, "solid m\n").body());
  };
  const auto running = up();
  const auto ended = up();
  const auto unclaimed = up();
  const auto now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  {
    std::lock_guard lock(rig.daemon->mutex);
    rig.daemon->job_list =
        Json{{"jobs",
              {{{"state", "forming"}, {"job", {{"model", running["path"]}}}, {"updated_unix_ms", 0}},
               {{"state", "done"},
                {"job", {{"model", ended["path"]}}},
                {"updated_unix_ms", now_ms - 2 * 3600 * 1000}}}}};
  }
  const auto gone = [&](const nlohmann::json& u) {
    return !fs::exists(rig.options.upload_dir / u["folder"].get<std::string>());
  };
  EXPECT_TRUE(eventually([&] { return gone(ended) && gone(unclaimed); }))
      << "ended two hours ago with a one-hour retention; no job names the third";
  EXPECT_FALSE(gone(running)) << "its job still forms";
}

TEST(Bridge, ABrowserThatStopsReadingIsDroppedAndTheOthersGetEverything)
{
  WebRig rig(test_name());
  // The default queue bound (4 MiB), above the reader's largest lag (one batch, below).
  rig.options.max_client_queue_bytes = std::size_t{4} << 20;
  rig.start();
  WsClient stuck(rig.server->port(), rig.origin(), {}, 4096);
  WsClient reader(rig.server->port(), rig.origin());
  ASSERT_TRUE(stuck.next() && reader.next());
  ASSERT_TRUE(eventually([&] { return rig.daemon->accepted.load() == 2; }));
  // 16 MB of notifications: more than the stuck browser's socket buffers (loopback TCP autotunes its
  // send buffer up to 4 MB) and its queue together. The reader asks for them in batches of 800 kB,
  // the next once it has the last, so it never lags by more than a batch however slowly it reads (a
  // sanitized client reads at a tenth of the flood's 40 MB/s), while the stuck one falls behind by all.
  constexpr int count = 4000;
  constexpr int batch = 200;
  int received = 0;
  bool in_order = true;
  for (int first = 0; first < count; first += batch) {
    reader.send(Json{{"jsonrpc", "2.0"},
                     {"id", 1},
                     {"method", "test.flood"},
                     {"params", {{"first", first}, {"count", first + batch}, {"bytes", 4000}}}}
                    .dump());
    bool replied = false;
    while (received < first + batch || !replied) {
      auto m = reader.next();
      ASSERT_TRUE(m) << "the reading browser lost messages after " << received;
      if (m->contains("id")) {
        replied = true;
        continue;
      }
      in_order = in_order && (*m)["params"]["seq"] == received;
      ++received;
    }
  }
  EXPECT_EQ(received, count);
  EXPECT_TRUE(in_order);
  EXPECT_TRUE(eventually([&] { return rig.on_loop([&] { return rig.server->clients(); }) == 1; }))
      << "the browser that did not read was dropped";
}
