#include "thermoform/base/version.hpp"

namespace thermoform::base {

std::string_view version() noexcept
{
  return THERMOFORM_VERSION;
}

}  // namespace thermoform::base
