#include "thermoform/base/clock.hpp"

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace thermoform::base {
namespace {

using namespace std::chrono_literals;

TEST(VirtualClock, MovesOnlyWhenAdvanced)
{
  VirtualClock clock;
  auto t0 = clock.now();
  EXPECT_EQ(clock.now(), t0);
  clock.advance(1500ms);
  EXPECT_EQ(clock.now() - t0, 1500ms);
  clock.advance(-5s);  // monotonic: ignored
  EXPECT_EQ(clock.now() - t0, 1500ms);
  clock.advance_to(t0 + 1s);  // in the past: ignored
  EXPECT_EQ(clock.now() - t0, 1500ms);
  clock.advance_to(t0 + 10s);
  EXPECT_EQ(clock.now() - t0, 10s);
}

TEST(VirtualClock, StartsAwayFromZeroOrWhereTold)
{
  EXPECT_EQ(VirtualClock().now().time_since_epoch(), 1h);
  const TimePoint start(42s);
  EXPECT_EQ(VirtualClock(start).now(), start);
  EXPECT_DOUBLE_EQ(VirtualClock().scale(), 1.0);
}

TEST(VirtualClock, ConcurrentAdvancesAllCount)
{
  VirtualClock clock;
  auto t0 = clock.now();
  std::vector<std::thread> threads;
  threads.reserve(4);
  for (int i = 0; i < 4; ++i) {
    threads.emplace_back([&] {
      for (int k = 0; k < 10000; ++k) {
        clock.advance(1ms);
        (void)clock.now();
      }
    });
  }
  for (auto& t : threads) {
    t.join();
  }
  EXPECT_EQ(clock.now() - t0, 40000ms);
}

TEST(VirtualClock, ConcurrentAdvanceToKeepsTheLatestAndNeverGoesBack)
{
  VirtualClock clock;
  const auto t0 = clock.now();
  std::atomic<bool> went_back{false};
  std::vector<std::thread> threads;
  threads.reserve(4);
  // Each writer walks its own interleaved targets; a reader checks every value it sees is >= the last.
  for (int i = 0; i < 3; ++i) {
    threads.emplace_back([&, i] {
      for (int k = 0; k < 10000; ++k) {
        clock.advance_to(t0 + std::chrono::milliseconds(3 * k + i));
      }
    });
  }
  threads.emplace_back([&] {
    auto last = clock.now();
    for (int k = 0; k < 30000; ++k) {
      auto now = clock.now();
      if (now < last) {
        went_back = true;
      }
      last = now;
    }
  });
  for (auto& t : threads) {
    t.join();
  }
  EXPECT_FALSE(went_back);
  EXPECT_EQ(clock.now() - t0, std::chrono::milliseconds(3 * 9999 + 2));
}

TEST(ScaledClock, StartsAtItsBasesInstantAndRunsFaster)
{
  VirtualClock base;
  base.advance(5s);
  ScaledClock scaled(base, 10.0);
  EXPECT_EQ(scaled.now(), base.now());
  auto t0 = scaled.now();
  base.advance(100ms);
  EXPECT_EQ(scaled.now() - t0, 1000ms);
  EXPECT_EQ(scaled.to_real(2s), 200ms);
  EXPECT_DOUBLE_EQ(scaled.scale(), 10.0);
}

TEST(ScaledClock, ScaleMultipliesThroughAStack)
{
  VirtualClock base;
  ScaledClock twice(base, 2.0);
  ScaledClock six_times(twice, 3.0);
  EXPECT_DOUBLE_EQ(six_times.scale(), 6.0);
  auto t0 = six_times.now();
  base.advance(1s);
  EXPECT_EQ(six_times.now() - t0, 6s);
}

TEST(ScaledClock, RejectsANonPositiveScale)
{
  VirtualClock base;
  EXPECT_THROW((void)ScaledClock(base, 0.0), std::invalid_argument);
  EXPECT_THROW((void)ScaledClock(base, -2.0), std::invalid_argument);
}

TEST(SteadyClock, IsMonotonicAndRealTime)
{
  SteadyClock clock;
  auto a = clock.now();
  auto b = clock.now();
  EXPECT_LE(a, b);
  EXPECT_DOUBLE_EQ(clock.scale(), 1.0);
}

TEST(Seconds, ConvertBothWays)
{
  EXPECT_DOUBLE_EQ(to_seconds(1500ms), 1.5);
  EXPECT_EQ(from_seconds(0.25), 250ms);
}

}  // namespace
}  // namespace thermoform::base
