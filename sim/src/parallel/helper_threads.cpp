#include "parallel/helper_threads.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

namespace thermoform::sim::detail {

namespace {

// Spins this long before blocking. The pieces of one Newton iteration come tens of microseconds apart
// (the serial work between fork-joins), and a blocked thread costs a futex wake, which on a virtual
// machine is an interrupt to the other virtual core: 4000 checks (about 1 us) left about 3000 futex
// calls in a 2.5k cone's run, 100 us leaves about 850 (docs/notes/solver-speed.md, "The helpers' spin").
constexpr std::chrono::microseconds kSpinTime{100};

// Returns once `value` no longer holds `old`: spins, then blocks in an atomic wait.
template <class T>
void wait_while_equal(const std::atomic<T>& value, T old)
{
  if (value.load(std::memory_order_acquire) != old) {
    return;
  }
  const auto started = std::chrono::steady_clock::now();
  for (int checks = 1; value.load(std::memory_order_acquire) == old; ++checks) {
    if (checks % 256 == 0 && std::chrono::steady_clock::now() - started >= kSpinTime) {
      value.wait(old, std::memory_order_acquire);
    }
  }
}

class HelperThreads {
 public:
  // Never destroyed: the helpers block in a wait when idle and end with the
  // process, so exit never waits on them.
  static HelperThreads& instance()
  {
    static auto* helpers = new HelperThreads;
    return *helpers;
  }

  HelperThreads(const HelperThreads&) = delete;
  HelperThreads& operator=(const HelperThreads&) = delete;
  ~HelperThreads() = delete;

  // False when another caller holds the helpers (another thread, or this one
  // from inside a piece).
  bool try_run(int pieces, PieceFunction function, void* context)
  {
    bool expected = false;
    if (!busy_.compare_exchange_strong(expected, true, std::memory_order_acquire)) {
      return false;
    }
    while (static_cast<int>(helpers_.size()) < pieces - 1) {
      auto helper = std::make_unique<Helper>();
      helper->piece = static_cast<int>(helpers_.size()) + 1;
      Helper* raw = helper.get();
      helper->thread = std::thread([this, raw] { serve(*raw); });
      helpers_.push_back(std::move(helper));
    }
    function_ = function;
    context_ = context;
    remaining_.store(pieces - 1, std::memory_order_relaxed);
    for (int piece = 1; piece < pieces; ++piece) {
      Helper& helper = *helpers_[static_cast<std::size_t>(piece) - 1];
      helper.start.fetch_add(1, std::memory_order_release);
      helper.start.notify_one();
    }
    function(context, 0);
    for (int left = remaining_.load(std::memory_order_acquire); left != 0;
         left = remaining_.load(std::memory_order_acquire)) {
      wait_while_equal(remaining_, left);
    }
    busy_.store(false, std::memory_order_release);
    return true;
  }

 private:
  HelperThreads() = default;

  struct Helper {
    std::thread thread;
    std::atomic<std::uint32_t> start{0};  // bumped once per piece to run
    int piece = 0;
  };

  [[noreturn]] void serve(Helper& helper)
  {
    std::uint32_t seen = 0;
    for (;;) {
      wait_while_equal(helper.start, seen);
      seen = helper.start.load(std::memory_order_acquire);
      function_(context_, helper.piece);
      if (remaining_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        remaining_.notify_one();
      }
    }
  }

  std::atomic<bool> busy_{false};  // a caller's pieces are on the helpers
  std::vector<std::unique_ptr<Helper>> helpers_;
  PieceFunction function_ = nullptr;
  void* context_ = nullptr;
  std::atomic<int> remaining_{0};
};

}  // namespace

void run_pieces(int pieces, PieceFunction function, void* context)
{
  if (pieces <= 1) {
    function(context, 0);
    return;
  }
  if (HelperThreads::instance().try_run(pieces, function, context)) {
    return;
  }
  std::vector<std::thread> threads;
  threads.reserve(static_cast<std::size_t>(pieces) - 1);
  for (int piece = 1; piece < pieces; ++piece) {
    threads.emplace_back([function, context, piece] { function(context, piece); });
  }
  function(context, 0);
  for (std::thread& thread : threads) {
    thread.join();
  }
}

}  // namespace thermoform::sim::detail
