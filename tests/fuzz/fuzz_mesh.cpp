// A model file through load_mold's two steps: read_mesh_file (also model_texture_paths' reader), the
// soup's contract checked between them, then build_mold's validation, closing and placement on the
// paper's machine. Built once per format (THERMOFORM_FUZZ_MESH_EXTENSION): the loader picks the
// format by extension.
#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "fuzz_support.hpp"
#include "mesh/mesh_soup.hpp"
#include "mesh/mold_loader.hpp"

using namespace thermoform;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  static fuzz::ScratchFile scratch(THERMOFORM_FUZZ_MESH_EXTENSION);
  static const sim::MachineProfile machine = sim::load_machine_profile(
      std::filesystem::path(THERMOFORM_SOURCE_DIR) / "config/machines/paper-former.json");
  sim::MoldLoadOptions options;
  options.check_machine_fit = false;
  const auto& path = scratch.write(data, size);
  fuzz::expect_clean<sim::InputError>([&] {
    const auto soup = sim::detail::read_mesh_file(path.string());
    // The soup's contract, which build_mold relies on.
    for (const auto& t : soup.triangles) {
      for (int v : t) {
        if (v < 0 || static_cast<std::size_t>(v) >= soup.positions.size()) {
          fuzz::contract_broken("read_mesh_file", "triangle refers to a missing vertex");
        }
      }
    }
    if (!soup.corner_uv.empty() && soup.corner_uv.size() != 3 * soup.triangles.size()) {
      fuzz::contract_broken("read_mesh_file", "corner UVs do not match the triangles");
    }
    if (soup.triangle_material.size() != soup.triangles.size()) {
      fuzz::contract_broken("read_mesh_file", "one material index per triangle");
    }
    for (int m : soup.triangle_material) {
      if (m < -1 || m >= static_cast<int>(soup.material_textures.size())) {
        fuzz::contract_broken("read_mesh_file", "material index out of range");
      }
    }
    (void)sim::detail::build_mold(soup, options, machine, path.string());
  });
  return 0;
}
