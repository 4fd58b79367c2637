#pragma once
// Deterministic fork-join over index ranges: the range [0, n) is cut into
// `threads` fixed contiguous pieces, so every index is always handled by the
// same piece and reductions can be summed in a fixed order.

#include <algorithm>

#include "parallel/helper_threads.hpp"

namespace thermoform::sim {

/// Calls `body(begin, end, piece)` for `threads` contiguous pieces of [0, n),
/// piece 0 on the calling thread. Exceptions from other pieces are not
/// supported: `body` must not throw.
template <class Body>
void parallel_for(int n, int threads, Body&& body)
{
  threads = std::max(1, std::min(threads, n / 256 + 1));
  if (threads == 1) {
    body(0, n, 0);
    return;
  }
  run_pieces(threads, [&body, n, threads](int piece) {
    const int begin = static_cast<int>(static_cast<long long>(n) * piece / threads);
    const int end = static_cast<int>(static_cast<long long>(n) * (piece + 1) / threads);
    body(begin, end, piece);
  });
}

/// Runs `part(0)` and `part(1)`: at once when `two_threads` (part 1 on a
/// helper thread), one after the other otherwise. `part` must not throw.
template <class Part>
void run_two_parts(bool two_threads, Part&& part)
{
  if (two_threads) {
    run_pieces(2, part);
  } else {
    part(0);
    part(1);
  }
}

}  // namespace thermoform::sim
