#include "thermoform/drivers/clock.hpp"

#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace thermoform::drivers {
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
  EXPECT_NE(t0.time_since_epoch().count(), 0);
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

TEST(ScaledClock, RunsFasterThanItsBase)
{
  VirtualClock base;
  ScaledClock scaled(base, 10.0);
  auto t0 = scaled.now();
  base.advance(100ms);
  EXPECT_EQ(scaled.now() - t0, 1000ms);
  EXPECT_EQ(scaled.to_real(2s), 200ms);
}

TEST(SteadyClock, IsMonotonic)
{
  SteadyClock clock;
  auto a = clock.now();
  auto b = clock.now();
  EXPECT_LE(a, b);
}

TEST(Seconds, ConvertBothWays)
{
  EXPECT_DOUBLE_EQ(to_seconds(1500ms), 1.5);
  EXPECT_EQ(from_seconds(0.25), 250ms);
}

}  // namespace
}  // namespace thermoform::drivers
