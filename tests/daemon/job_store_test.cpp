#include "thermoform/daemon_core/job_store.hpp"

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
  EXPECT_EQ(store.create(spec()).id, "j3") << "ids are never reused";
  EXPECT_FALSE(store.get("j99"));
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
