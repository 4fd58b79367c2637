// The round trip of a cache line between the calling thread and the helper (bench's first line).
#include "parallel/core_round_trip.hpp"

#include <chrono>

#include <gtest/gtest.h>

namespace thermoform::sim {
namespace {

TEST(CoreRoundTrip, TimesEveryRoundTripOfEachBatch)
{
  const CoreRoundTrip trip = measure_core_round_trip(3, 1000, std::chrono::seconds(30));
  EXPECT_EQ(trip.round_trips, 3000);
  EXPECT_GT(trip.nanoseconds, 0.0);
}

TEST(CoreRoundTrip, StopsAtItsBudget)
{
  // Far more round trips than 20 ms allows on any machine (each takes at least tens of ns).
  const auto started = std::chrono::steady_clock::now();
  const CoreRoundTrip trip = measure_core_round_trip(1000, 1000000, std::chrono::milliseconds(20));
  const auto elapsed = std::chrono::steady_clock::now() - started;
  EXPECT_LT(elapsed, std::chrono::seconds(5));
  EXPECT_GT(trip.round_trips, 0);
  EXPECT_LT(trip.round_trips, 1000 * 1000000);
  EXPECT_GT(trip.nanoseconds, 0.0);
}

}  // namespace
}  // namespace thermoform::sim
