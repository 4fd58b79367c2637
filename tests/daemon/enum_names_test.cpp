// Job states and forming steps go on the wire (job.state, machine.state, job.progress) and into the
// jobs table by name: the names must not change when the tables move.
#include <gtest/gtest.h>

#include "thermoform/daemon_core/forming.hpp"
#include "thermoform/daemon_core/job_store.hpp"

namespace thermoform::daemon_core {
namespace {

TEST(DaemonEnumNames, JobStatesKeepTheirProtocolNames)
{
  const std::pair<JobState, const char*> expected[] = {
      {JobState::submitted, "submitted"}, {JobState::planning, "planning"},
      {JobState::planned, "planned"},     {JobState::forming, "forming"},
      {JobState::done, "done"},           {JobState::failed, "failed"},
      {JobState::cancelled, "cancelled"}, {JobState::interrupted, "interrupted"}};
  for (const auto& [state, name] : expected) {
    EXPECT_EQ(base::name_of(state), name);
    EXPECT_EQ(base::from_name<JobState>(name), state);
  }
  EXPECT_FALSE(base::from_name<JobState>("Done"));
}

TEST(DaemonEnumNames, FormingStepsKeepTheirProtocolNames)
{
  EXPECT_EQ(base::name_of(FormingStep::idle), "idle");
  EXPECT_EQ(base::name_of(FormingStep::await_sheet), "await_sheet");
  EXPECT_EQ(base::name_of(FormingStep::heating), "heating");
  EXPECT_EQ(base::name_of(FormingStep::transfer), "transfer");
  EXPECT_EQ(base::name_of(FormingStep::vacuum), "vacuum");
  EXPECT_EQ(base::name_of(FormingStep::await_removal), "await_removal");
}

}  // namespace
}  // namespace thermoform::daemon_core
