// The print-queue spool with real inotify on a temporary directory.
#include "thermoform/daemon_core/spool.hpp"

#include <fstream>

#include <gtest/gtest.h>

#include "support/daemon_fixture.hpp"

using namespace thermoform::daemon_core;
using namespace thermoform::daemon_core::testing;
using thermoform::protocol::Json;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

class SpoolTest : public ::testing::Test {
 protected:
  DaemonFixture f{::testing::UnitTest::GetInstance()->current_test_info()->name()};
  std::unique_ptr<Spool> spool;
  fs::path incoming;

  void SetUp() override
  {
    f.config.spool_dir = f.dir / "spool";
    incoming = f.config.spool_dir / "incoming";
    f.start();
    spool = std::make_unique<Spool>(f.io, f.config.spool_dir, *f.daemon);
    f.on_loop([&] { spool->start(); });
  }
  void TearDown() override
  {
    f.on_loop([&] { spool->stop(); });
    f.stop();
  }

  static bool wait_for(const fs::path& p, std::chrono::milliseconds timeout = 3s)
  {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      if (fs::exists(p)) {
        return true;
      }
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }

  static void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }
};

}  // namespace

TEST_F(SpoolTest, AValidFileIsAcceptedAndSubmitted)
{
  write(incoming / "good.json", R"({"model": "../../models/m.stl", "material": "pvc", "machine": "test"})");
  ASSERT_TRUE(wait_for(f.config.spool_dir / "accepted" / "good.json"));
  EXPECT_FALSE(fs::exists(incoming / "good.json"));
  auto c = f.client();
  auto jobs = c->call("job.list")["jobs"];
  ASSERT_EQ(jobs.size(), 1U);
  EXPECT_EQ(jobs[0]["job"]["model"], fs::canonical(f.dir / "models" / "m.stl").string())
      << "resolved against the job file's directory";
}

TEST_F(SpoolTest, AnInvalidFileIsRejectedWithTheReasonBesideIt)
{
  write(incoming / "bad.json", R"({"model": "../../models/m.stl", "material": 7, "machine": "test"})");
  const auto error_file = f.config.spool_dir / "rejected" / "bad.json.error.json";
  ASSERT_TRUE(wait_for(error_file));
  EXPECT_TRUE(fs::exists(f.config.spool_dir / "rejected" / "bad.json"));
  auto error = Json::parse(std::ifstream(error_file));
  EXPECT_NE(error["error"].get<std::string>().find("job.material: expected a string"), std::string::npos)
      << error.dump();
  write(incoming / "garbage.json", "{ not json");
  ASSERT_TRUE(wait_for(f.config.spool_dir / "rejected" / "garbage.json.error.json"));
  EXPECT_EQ(f.client()->call("job.list")["jobs"].size(), 0U);
}

TEST_F(SpoolTest, AFileStillBeingWrittenIsNotReadHalfWay)
{
  {
    std::ofstream out(incoming / "slow.json");
    out << R"({"model": "../../models/m.stl",)" << std::flush;
    std::this_thread::sleep_for(300ms);  // open for writing: no IN_CLOSE_WRITE yet
    EXPECT_TRUE(fs::exists(incoming / "slow.json"));
    EXPECT_FALSE(fs::exists(f.config.spool_dir / "rejected" / "slow.json"));
    out << R"( "material": "pvc", "machine": "test"})";
  }
  ASSERT_TRUE(wait_for(f.config.spool_dir / "accepted" / "slow.json"));
  // Written under a dot name and renamed in (IN_MOVED_TO) works too.
  write(incoming / ".renamed.json",
        R"({"model": "../../models/m.stl", "material": "pvc", "machine": "test"})");
  std::this_thread::sleep_for(100ms);
  EXPECT_TRUE(fs::exists(incoming / ".renamed.json")) << "dot files are ignored";
  fs::rename(incoming / ".renamed.json", incoming / "renamed.json");
  ASSERT_TRUE(wait_for(f.config.spool_dir / "accepted" / "renamed.json"));
}

TEST_F(SpoolTest, APathEscapingTheRootsIsRejected)
{
  write(incoming / "escape.json",
        R"({"model": "../../../../../../etc/passwd", "material": "pvc", "machine": "test"})");
  const auto error_file = f.config.spool_dir / "rejected" / "escape.json.error.json";
  ASSERT_TRUE(wait_for(error_file));
  auto error = Json::parse(std::ifstream(error_file));
  EXPECT_NE(error["error"].get<std::string>().find("outside the allowed roots"), std::string::npos)
      << error.dump();
}

// Regression (kill -9 test, tests/daemon/storage_kill_slow_test.cpp): the spool moved the file to
// accepted/ before its job was committed, so a daemon killed in between lost the job for good.
// Now the job is committed first under its accepted/ name; a restart that finds the file still in
// incoming/ only moves it.
TEST_F(SpoolTest, AFileWhoseJobWasCommittedBeforeAKillIsMovedNotSubmittedAgain)
{
  const std::string text = R"({"model": "../../models/m.stl", "material": "pvc", "machine": "test"})";
  const auto committed = f.on_loop(
      [&] { return f.daemon->submit(f.daemon->validate_job(Json::parse(text), incoming), "again.json").id; });
  write(incoming / ".again.json", text);
  fs::rename(incoming / ".again.json", incoming / "again.json");
  ASSERT_TRUE(wait_for(f.config.spool_dir / "accepted" / "again.json"));
  auto jobs = f.client()->call("job.list")["jobs"];
  ASSERT_EQ(jobs.size(), 1U) << jobs.dump();
  EXPECT_EQ(jobs[0]["id"], committed);
  // A different file under the same name later is a new job.
  fs::remove(f.config.spool_dir / "accepted" / "again.json");
  write(incoming / "again.json", R"({"model": "../../models/m.stl", "material": "pvc", "machine": "test",
                                     "name": "another"})");
  ASSERT_TRUE(wait_for(f.config.spool_dir / "accepted" / "again.json"));
  EXPECT_EQ(f.client()->call("job.list")["jobs"].size(), 2U);
}
