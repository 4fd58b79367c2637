#include "thermoform/sim/version.hpp"

namespace thermoform::sim {

std::string_view version() noexcept
{
  return THERMOFORM_VERSION;
}

}  // namespace thermoform::sim
