#include "thermoform/drivers/result.hpp"

#include <fmt/format.h>

#include <utility>

namespace thermoform::drivers {

Error Error::make(std::string device, std::string address, ErrorCode code, const std::string& problem,
                  int detail_code)
{
  Error e;
  e.message = address.empty() ? fmt::format("{}: {}", device, problem)
                              : fmt::format("{}: {}: {}", device, address, problem);
  e.device = std::move(device);
  e.address = std::move(address);
  e.code = code;
  e.detail_code = detail_code;
  return e;
}

}  // namespace thermoform::drivers
