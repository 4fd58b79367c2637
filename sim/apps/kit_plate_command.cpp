// thermoform-sim kit-plate --machine NAME --out plate.stl: the fixing plate of the fabrication kit
// (docs/kit.md), the same for every model of a machine.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <string>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/kit.hpp"
#include "thermoform/sim/profile_loader.hpp"

#include "commands.hpp"

namespace thermoform::sim::cli {

namespace {

struct KitPlateCommand {
  std::string machine = "paper-former";
  std::filesystem::path config_dir;
  std::filesystem::path out;
};

}  // namespace

void add_kit_plate_command(CLI::App& app, int& exit_code)
{
  auto options = std::make_shared<KitPlateCommand>();
  CLI::App* cmd = app.add_subcommand(
      "kit-plate", "write the fixing plate of the fabrication kit (STL, mm, docs/kit.md) for a machine");
  cmd->add_option("--machine", options->machine, "machine profile name or path")->capture_default_str();
  cmd->add_option("--config-dir", options->config_dir, "profile directory (default: the installed config)");
  cmd->add_option("--out", options->out, "STL file to write")->required();
  cmd->callback([options, &exit_code] {
    try {
      const std::filesystem::path config =
          options->config_dir.empty() ? default_config_dir() : options->config_dir;
      const MachineProfile machine = resolve_machine(options->machine, config);
      write_kit_plate_stl(machine, options->out);
      const Eigen::Vector2d size = kit_plate_size_mm(machine);
      fmt::print("wrote {} ({:g} x {:g} x {:g} mm, {:g} mm holes every {:g} mm)\n", options->out.string(),
                 size.x(), size.y(), machine.kit.plate_thickness_mm, machine.plate_hole_diameter_mm,
                 machine.plate_hole_pitch_mm);
      exit_code = 0;
    } catch (const InputError& e) {
      fmt::print(stderr, "{}\n", e.what());
      exit_code = 2;
    }
  });
}

}  // namespace thermoform::sim::cli
