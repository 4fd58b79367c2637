// thermoformd.json, as load_config reads it (strict JSON, then parse_config).
#include "thermoform/base/strict_json.hpp"
#include "thermoform/daemon_core/config.hpp"

#include "fuzz_support.hpp"

using namespace thermoform;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  fuzz::expect_clean<base::JsonError>([&] {
    const auto document = base::parse_json_text(fuzz::as_text(data, size), "thermoformd.json");
    (void)daemon_core::parse_config(document, "thermoformd.json", "/etc/thermoform");
  });
  return 0;
}
