// Material and machine profiles (config/materials, config/machines) through the text entry points
// load_material_profile / load_machine_profile call. The first byte picks which.
#include "thermoform/base/strict_json.hpp"
#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "fuzz_support.hpp"

using namespace thermoform;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  if (size == 0) {
    return 0;
  }
  const std::string text(fuzz::as_text(data + 1, size - 1));
  fuzz::expect_clean<sim::InputError, base::JsonError>([&] {
    if (data[0] % 2 == 0) {
      (void)sim::parse_material_profile(text, "material.json");
    } else {
      (void)sim::parse_machine_profile(text, "machine.json");
    }
  });
  return 0;
}
