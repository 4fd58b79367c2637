// The helper threads: pieces run at once, whether the helper was spinning or had blocked.
#include "parallel/helper_threads.hpp"

#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

namespace thermoform::sim {
namespace {

// Both pieces must be running at the same time to meet; a piece that waits in vain gives up after
// `patience`, so a helper that never wakes fails the test instead of hanging it.
bool pieces_meet(std::chrono::milliseconds patience)
{
  std::atomic<int> arrived{0};
  bool met[2] = {false, false};
  run_pieces(2, [&](int piece) {
    arrived.fetch_add(1);
    const auto started = std::chrono::steady_clock::now();
    while (arrived.load() < 2) {
      if (std::chrono::steady_clock::now() - started > patience) {
        return;
      }
    }
    met[piece] = true;
  });
  return met[0] && met[1];
}

TEST(HelperThreads, PiecesMeetWhileTheHelperSpinsAndAfterItBlocked)
{
  for (int round = 0; round < 50; ++round) {  // back to back: the helper is still spinning
    ASSERT_TRUE(pieces_meet(std::chrono::seconds(10))) << "round " << round;
  }
  for (int round = 0; round < 5; ++round) {  // far past the spin: the helper blocked and is woken
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_TRUE(pieces_meet(std::chrono::seconds(10))) << "after a pause, round " << round;
  }
}

}  // namespace
}  // namespace thermoform::sim
