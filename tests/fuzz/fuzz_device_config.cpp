// A device config (config/devices/*.json), through parse_device_config as load_device_config uses it.
#include "thermoform/base/strict_json.hpp"
#include "thermoform/drivers/device_config.hpp"

#include "fuzz_support.hpp"

using namespace thermoform;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  fuzz::expect_clean<base::JsonError>([&] {
    const auto config = drivers::parse_device_config(std::string(fuzz::as_text(data, size)), "device.json");
    for (const auto& binding : config.signals) {
      if (config.binding(binding.signal) == nullptr) {
        fuzz::contract_broken("parse_device_config", "a bound signal cannot be looked up");
      }
    }
  });
  return 0;
}
