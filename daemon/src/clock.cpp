#include <stdexcept>

#include "thermoform/daemon_core/machine_port.hpp"

namespace thermoform::daemon_core {

ScaledSteadyClock::ScaledSteadyClock(double scale) : scale_(scale), origin_(std::chrono::steady_clock::now())
{
  if (!(scale > 0.0)) {
    throw std::invalid_argument("time scale must be > 0");
  }
}

Clock::time_point ScaledSteadyClock::now() const
{
  const auto real = std::chrono::steady_clock::now() - origin_;
  const auto scaled = std::chrono::duration_cast<duration>(
      std::chrono::duration<double, std::nano>(static_cast<double>(real.count()) * scale_));
  return time_point(origin_.time_since_epoch() + scaled);
}

}  // namespace thermoform::daemon_core
