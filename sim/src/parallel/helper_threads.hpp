#pragma once
// Persistent helper threads for the fork-join parts of a simulation. A Newton
// iteration of the 2.5k cone forks and joins a few times in a millisecond, and
// starting a thread for each costs 40-110 us; a helper that is already
// running starts a piece in a few microseconds.

#include <type_traits>

namespace thermoform::sim {

namespace detail {
using PieceFunction = void (*)(void* context, int piece);
void run_pieces(int pieces, PieceFunction function, void* context);
}  // namespace detail

/// Calls `body(piece)` for every piece in [0, pieces) at the same time: piece
/// 0 on the calling thread, the others on the process's helper threads
/// (started on first use, kept until exit). While another caller holds the
/// helpers, the pieces get threads of their own. The pieces always run
/// concurrently, so they may wait on each other. `body` must not throw.
template <class Body>
void run_pieces(int pieces, Body&& body)
{
  using Callable = std::remove_reference_t<Body>;
  detail::run_pieces(
      pieces, [](void* context, int piece) { (*static_cast<Callable*>(context))(piece); },
      const_cast<void*>(static_cast<const void*>(&body)));
}

}  // namespace thermoform::sim
