#include "thermoform/protocol/version.hpp"

namespace thermoform::protocol {

std::string_view version() noexcept
{
  return THERMOFORM_VERSION;
}

}  // namespace thermoform::protocol
