// The machine loop on its own thread: deadlines woken on time whatever the scan period, the e-stop
// ahead of queued commands, and the API served from the snapshot while a scan holds the bus.
#include "thermoform/daemon_core/machine_loop.hpp"

#include <algorithm>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/daemon_fixture.hpp"
#include "support/fake_machine.hpp"

using namespace thermoform::daemon_core;
using namespace thermoform::daemon_core::testing;
namespace base = thermoform::base;
using namespace std::chrono_literals;

namespace {

std::string test_name()
{
  return ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

/// A machine loop whose hand-overs to the event loop run in place, recording the output changes.
struct LoopRig {
  FakeMachine machine;
  base::SteadyClock clock;
  std::mutex mutex;
  std::vector<std::pair<bool, base::TimePoint>> heater;  ///< heater changes, under mutex
  std::unique_ptr<MachineLoop> loop;

  explicit LoopRig(double scan_period_ms, std::chrono::milliseconds scan_delay = 0ms)
  {
    machine.scan_delay = scan_delay;
    FormingEvents events;
    events.output_changed = [this](const std::string& output, bool on, base::TimePoint at) {
      if (output == "heater") {
        std::lock_guard lock(mutex);
        heater.emplace_back(on, at);
      }
    };
    loop = std::make_unique<MachineLoop>(machine, clock, ClipLimits{}, events, 600.0, scan_period_ms,
                                         [](const std::function<void()>& fn) { fn(); });
    loop->start();
  }

  /// Runs fn on the machine thread and waits for its result.
  template <typename F>
  auto on_machine(F fn) -> decltype(fn(std::declval<FormingController&>()))
  {
    using R = decltype(fn(std::declval<FormingController&>()));
    std::promise<R> done;
    auto result = done.get_future();
    loop->submit([&](FormingController& c) { done.set_value(fn(c)); });
    return result.get();
  }
};

}  // namespace

TEST(MachineLoop, HeaterOffAtTheDeadlineNotAtTheNextScan)
{
  // Scans 0.5 s apart that hold the bus for 0.15 s each: only a wake at the deadline that switches the
  // heater off before scanning ends a 0.3 s heat on time.
  LoopRig rig(500.0, 150ms);
  ASSERT_EQ(rig.on_machine([](FormingController& c) {
    return c.start("j1", HeatRecipe{0.3, 20.0, 1.0});
  }),
            std::nullopt);
  ASSERT_EQ(rig.on_machine([](FormingController& c) { return c.confirm("j1", "sheet_loaded"); }),
            std::nullopt);
  std::this_thread::sleep_for(700ms);
  std::lock_guard lock(rig.mutex);
  std::optional<base::TimePoint> on;
  std::optional<double> heat_s;
  for (const auto& [is_on, at] : rig.heater) {
    if (is_on) {
      on = at;
    } else if (on) {
      heat_s = base::to_seconds(at - *on);
    }
  }
  ASSERT_TRUE(heat_s) << "the heater did not go off";
  EXPECT_NEAR(*heat_s, 0.3, 0.02);
  EXPECT_EQ(rig.loop->snapshot()->step, FormingStep::transfer);
}

TEST(MachineLoop, TheEstopGoesAheadOfQueuedCommands)
{
  LoopRig rig(10.0);
  std::mutex mutex;
  std::vector<std::string> order;
  auto record = [&](const std::string& what) {
    std::lock_guard lock(mutex);
    order.push_back(what);
  };
  std::promise<void> busy;
  rig.loop->submit([&](FormingController&) {
    busy.set_value();
    std::this_thread::sleep_for(50ms);  // the machine thread is busy while the next two are queued
    record("first");
  });
  busy.get_future().wait();
  rig.loop->submit([&](FormingController&) { record("second"); });
  std::promise<void> stopped;
  rig.loop->estop("e-stop requested by an operator", [&](FormingController& c) {
    record(c.faulted() ? "estop" : "estop without latch");
    stopped.set_value();
  });
  stopped.get_future().wait();
  (void)rig.on_machine([](FormingController&) { return 0; });
  std::lock_guard lock(mutex);
  EXPECT_EQ(order, (std::vector<std::string>{"first", "estop", "second"}));
  EXPECT_TRUE(rig.loop->snapshot()->faulted);
  EXPECT_EQ(rig.loop->snapshot()->fault_reason, "e-stop requested by an operator");
}

TEST(MachineLoop, StatusIsAnsweredWhileAScanHoldsTheBus)
{
  DaemonFixture f(test_name());
  f.machine.scan_delay = 100ms;  // every scan holds the machine thread for 100 ms
  f.start();
  auto c = f.client();
  std::vector<double> ms;
  for (int i = 0; i < 40; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(c->call("machine.status")["inputs"]["connected"], true);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    std::this_thread::sleep_for(7ms);  // land at every phase of the scans
  }
  std::sort(ms.begin(), ms.end());
  EXPECT_LT(ms[ms.size() / 2], 10.0) << "median round trip, ms: the event loop waited for the bus";
  EXPECT_LT(ms.back(), 60.0) << "slowest round trip, ms";
}

TEST(MachineLoop, TheEstopWaitsForOneBusTransactionNotTheWholeScan)
{
  DaemonFixture f(test_name());
  f.machine.scan_delay = 300ms;  // three transactions of 100 ms each
  f.start();
  auto c = f.client();
  std::vector<double> ms;
  for (int i = 0; i < 5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20 + 53 * i));  // at different scan phases
    const auto t0 = std::chrono::steady_clock::now();
    auto status = c->call("machine.estop");
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    EXPECT_EQ(status["faulted"], true) << "the reply shows the latch the e-stop set";
    EXPECT_FALSE(f.on_machine([&] { return f.machine.heater || f.machine.pump; }));
    (void)c->call("machine.reset");
  }
  std::sort(ms.begin(), ms.end());
  EXPECT_LT(ms.back(), 200.0) << "slowest e-stop round trip, ms: it waited for more than one transaction";
  EXPECT_GT(f.on_machine([&] { return f.machine.interrupted_scans; }), 0);
}
