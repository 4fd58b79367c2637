// A calibration measurement file (docs/calibration.md) through load_measurements.
#include "thermoform/base/strict_json.hpp"
#include "thermoform/sim/calibration.hpp"
#include "thermoform/sim/errors.hpp"

#include "fuzz_support.hpp"

using namespace thermoform;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  static fuzz::ScratchFile scratch(".json");
  const auto& path = scratch.write(data, size);
  fuzz::expect_clean<sim::InputError, base::JsonError>([&] {
    const auto measurements = sim::load_measurements(path, 150.0, 150.0);
    (void)measurements;
  });
  return 0;
}
