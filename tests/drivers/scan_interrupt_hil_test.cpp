// A scan over real Modbus gives up between two transactions when its interrupt flag is set (the daemon's
// e-stop waiting for the bus), keeps the connection, and the next scan reads everything.
#include <atomic>
#include <thread>

#include <gtest/gtest.h>

#include "support/modbus_backends.hpp"

namespace thermoform::drivers::testing {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

TEST(ScanInterrupt, AScanGivesUpAfterTheTransactionOnTheWire)
{
  // Every reply 60 ms late: a scan (three requests) takes 180 ms.
  ModbusBackend backend(false, {"--delay-replies", "60"});
  auto& io = backend.io();
  ASSERT_TRUE(io.scan().ok());
  std::atomic<bool> urgent{false};
  io.set_scan_interrupt(&urgent);

  auto t0 = Clock::now();
  std::thread raise([&] {
    std::this_thread::sleep_for(30ms);  // during the first request
    urgent = true;
  });
  auto given_up = io.scan();
  const auto waited = Clock::now() - t0;
  raise.join();
  ASSERT_FALSE(given_up.ok());
  EXPECT_EQ(given_up.error().code, ErrorCode::interrupted) << given_up.error().message;
  EXPECT_LT(waited, 130ms) << "waited for more than the transaction on the wire";
  EXPECT_EQ(io.connection(), ConnectionState::connected) << "an interrupt closes nothing";

  urgent = false;
  t0 = Clock::now();
  auto full = io.scan();
  ASSERT_TRUE(full.ok()) << full.error().message;
  EXPECT_GE(Clock::now() - t0, 170ms) << "the next scan reads all three tables again";
  urgent = true;
  EXPECT_TRUE(io.all_off().ok()) << "outputs are written whatever the flag says";
  io.set_scan_interrupt(nullptr);
}

}  // namespace
}  // namespace thermoform::drivers::testing
