#include "thermoform/daemon_core/job_store.hpp"

#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

using namespace thermoform::daemon_core;
namespace fs = std::filesystem;

namespace {
class Store : public ::testing::Test {
 protected:
  fs::path dir =
      fs::temp_directory_path() / ("tf_store_" + std::to_string(::getpid()) + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  void SetUp() override
  {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  thermoform::protocol::JobSpec spec()
  {
    thermoform::protocol::JobSpec s;
    s.model = "/m.stl";
    s.material = "pvc";
    s.machine = "mayku";
    return s;
  }
};
}  // namespace

TEST_F(Store, JobsHistoryAndAuditSurviveReopening)
{
  {
    JobStore store(dir / "jobs.db");
    auto a = store.create(spec());
    auto b = store.create(spec());
    EXPECT_EQ(a.id, "j1");
    EXPECT_EQ(b.id, "j2");
    store.set_state(a.id, JobState::planning);
    store.set_plan(a.id, "abc123", "/out/j1", {{"pattern_pdf", "/out/j1/pattern.pdf"}});
    store.set_state(a.id, JobState::planned);
    store.audit({5'000'000'000, 1, "heater", true, "j1"});
    store.audit({305'000'000'000, 2, "heater", false, "j1"});
  }
  JobStore store(dir / "jobs.db");
  auto jobs = store.list();
  ASSERT_EQ(jobs.size(), 2U);
  EXPECT_EQ(jobs[0].state, JobState::planned);
  EXPECT_EQ(jobs[0].material_hash, "abc123");
  EXPECT_EQ(jobs[0].plan_result["pattern_pdf"], "/out/j1/pattern.pdf");
  EXPECT_EQ(jobs[0].spec.material, "pvc");
  auto history = store.history("j1");
  ASSERT_EQ(history.size(), 3U);
  EXPECT_EQ(history[1].state, JobState::planning);
  auto audit = store.audit_log();
  ASSERT_EQ(audit.size(), 2U);
  EXPECT_EQ(audit[1].clock_ns - audit[0].clock_ns, 300'000'000'000);
  EXPECT_FALSE(audit[1].on);
  EXPECT_DOUBLE_EQ(store.heater_on_seconds("j1"), 300.0) << "from the audit log's on and off";
  EXPECT_DOUBLE_EQ(store.heater_on_seconds("j2"), 0.0);
  EXPECT_EQ(store.create(spec()).id, "j3") << "ids are never reused";
  EXPECT_FALSE(store.get("j99"));
}

TEST_F(Store, FindingsAreStoredWithThePlanAndOlderStoresGainTheColumn)
{
  {
    JobStore store(dir / "jobs.db");
    auto a = store.create(spec());
    store.set_plan(a.id, "abc123", "/out/j1", nlohmann::json::object(),
                   nlohmann::json::array({{{"kind", "web"}, {"severity", "warning"}}}));
  }
  JobStore store(dir / "jobs.db");
  const auto job = store.get("j1");
  ASSERT_TRUE(job);
  ASSERT_EQ(job->findings.size(), 1U);
  EXPECT_EQ(job->findings[0]["kind"], "web");

  // A store written before findings were kept: its jobs table has no such column.
  const auto old_path = dir / "old.db";
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(old_path.c_str(), &db), SQLITE_OK);
  const char* old_schema =
      "CREATE TABLE jobs (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT UNIQUE NOT NULL,"
      " spec TEXT NOT NULL, state TEXT NOT NULL, reason TEXT NOT NULL DEFAULT '',"
      " material_hash TEXT NOT NULL DEFAULT '', plan_dir TEXT NOT NULL DEFAULT '',"
      " plan_result TEXT NOT NULL DEFAULT '{}', progress REAL NOT NULL DEFAULT 0,"
      " created_ms INTEGER NOT NULL, updated_ms INTEGER NOT NULL);";
  ASSERT_EQ(sqlite3_exec(db, old_schema, nullptr, nullptr, nullptr), SQLITE_OK);
  const std::string insert = "INSERT INTO jobs (id, spec, state, created_ms, updated_ms) VALUES ('j1', '" +
                             thermoform::protocol::to_json(spec()).dump() + "', 'planned', 1, 1);";
  ASSERT_EQ(sqlite3_exec(db, insert.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  JobStore upgraded(old_path);
  const auto old_job = upgraded.get("j1");
  ASSERT_TRUE(old_job);
  EXPECT_EQ(old_job->state, JobState::planned);
  EXPECT_TRUE(old_job->findings.is_array());
  EXPECT_TRUE(old_job->findings.empty());
}

TEST_F(Store, RecoveryInterruptsFormingKeepsPlannedAndRequeuesPlanning)
{
  {
    JobStore store(dir / "jobs.db");
    for (int i = 0; i < 4; ++i) {
      (void)store.create(spec());
    }
    store.set_state("j1", JobState::forming);
    store.set_state("j2", JobState::planned);
    store.set_state("j3", JobState::planning);
    store.set_state("j4", JobState::done);
  }  // "crash": nothing else written
  JobStore store(dir / "jobs.db");
  auto recovery = store.recover();
  EXPECT_EQ(recovery.interrupted, std::vector<std::string>{"j1"});
  EXPECT_EQ(recovery.requeued, std::vector<std::string>{"j3"});
  EXPECT_EQ(store.get("j1")->state, JobState::interrupted);
  EXPECT_NE(store.get("j1")->reason.find("discard the sheet"), std::string::npos);
  EXPECT_EQ(store.get("j2")->state, JobState::planned);
  EXPECT_EQ(store.get("j3")->state, JobState::submitted);
  EXPECT_EQ(store.get("j4")->state, JobState::done);
}

TEST_F(Store, UsesWriteAheadLogging)
{
  JobStore store(dir / "jobs.db");
  (void)store.create(spec());
  EXPECT_TRUE(fs::exists(dir / "jobs.db-wal"));
}

TEST_F(Store, UnopenablePathNamesTheFile)
{
  try {
    JobStore store(dir / "missing" / "jobs.db");
    FAIL();
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("missing/jobs.db"), std::string::npos) << e.what();
  }
}
