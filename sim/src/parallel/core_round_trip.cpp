#include "parallel/core_round_trip.hpp"

#include <algorithm>
#include <atomic>
#include <limits>

#include "parallel/helper_threads.hpp"

namespace thermoform::sim {

CoreRoundTrip measure_core_round_trip(int batches, int batch, std::chrono::nanoseconds budget)
{
  using Clock = std::chrono::steady_clock;
  constexpr long kStop = -1;
  // Odd values go to the helper, even ones come back; its own line, so nothing else shares it.
  alignas(64) std::atomic<long> ball{0};
  CoreRoundTrip result;
  double best = std::numeric_limits<double>::infinity();
  const Clock::time_point deadline = Clock::now() + budget;
  run_pieces(2, [&](int piece) {
    if (piece == 1) {
      for (;;) {
        long seen = ball.load(std::memory_order_acquire);
        while (seen % 2 == 0 && seen != kStop) {
          seen = ball.load(std::memory_order_acquire);
        }
        if (seen == kStop) {
          return;
        }
        ball.store(seen + 1, std::memory_order_release);
      }
    }
    long value = 0;
    for (int b = 0; b < batches && Clock::now() < deadline; ++b) {
      const Clock::time_point started = Clock::now();
      int done = 0;
      for (; done < batch; ++done) {
        ball.store(value + 1, std::memory_order_release);
        while (ball.load(std::memory_order_acquire) != value + 2) {
        }
        value += 2;
        if (done % 256 == 255 && Clock::now() >= deadline) {
          ++done;
          break;
        }
      }
      const double elapsed = std::chrono::duration<double, std::nano>(Clock::now() - started).count();
      best = std::min(best, elapsed / done);
      result.round_trips += done;
    }
    ball.store(kStop, std::memory_order_release);
  });
  result.nanoseconds = result.round_trips > 0 ? best : 0.0;
  return result;
}

}  // namespace thermoform::sim
