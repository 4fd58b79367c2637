#pragma once
// How far apart the calling thread and the helper thread are: the time a cache line takes to go to
// the helper's core and back. On a virtual machine whose two cores the host moves around it tells
// the states apart: on the AMD EPYC machine of docs/sim.md ("The machine's two states") 90-145 ns
// when they are close, 290-430 ns when they are far apart, and a split factorisation whose data
// crosses between them slows down with it.

#include <chrono>

namespace thermoform::sim {

struct CoreRoundTrip {
  double nanoseconds = 0.0;  ///< per round trip, the fastest of the batches
  int round_trips = 0;       ///< timed in all
};

/// Bounces one cache line between this thread and a helper, in batches of `batch` round trips,
/// until `batches` are done or `budget` has passed (a helper that is not running would otherwise
/// take a time slice per round trip).
CoreRoundTrip measure_core_round_trip(int batches = 5, int batch = 20000,
                                      std::chrono::nanoseconds budget = std::chrono::milliseconds(200));

}  // namespace thermoform::sim
