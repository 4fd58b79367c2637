#include "thermoform/daemon_core/version.hpp"

#include <fmt/format.h>

#include "thermoform/drivers/version.hpp"
#include "thermoform/protocol/version.hpp"
#include "thermoform/sim/version.hpp"

namespace thermoform::daemon_core {

std::string_view version() noexcept
{
  return THERMOFORM_VERSION;
}

std::string version_banner()
{
  return fmt::format("thermoformd {} (sim {}, drivers {}, protocol {})", version(), sim::version(),
                     drivers::version(), protocol::version());
}

}  // namespace thermoform::daemon_core
