#include "thermoform/drivers/version.hpp"

namespace thermoform::drivers {

std::string_view version() noexcept
{
  return THERMOFORM_VERSION;
}

}  // namespace thermoform::drivers
