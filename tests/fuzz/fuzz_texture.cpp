// A texture image (PNG or JPEG, chosen by its first bytes) through load_texture.
#include "thermoform/sim/errors.hpp"

#include "fuzz_support.hpp"
#include "pattern/texture.hpp"

using namespace thermoform;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  static fuzz::ScratchFile scratch(".img");
  const auto& path = scratch.write(data, size);
  fuzz::expect_clean<sim::InputError>([&] {
    const auto texture = sim::load_texture(path.string());
    if (texture.empty()) {
      fuzz::contract_broken("load_texture", "returned an empty texture");
    }
    (void)texture.texel(texture.width() - 1, texture.height() - 1);
    (void)texture.sample({0.5, 0.5});
  });
  return 0;
}
