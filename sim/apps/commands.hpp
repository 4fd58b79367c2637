#pragma once
// Each thermoform-sim subcommand lives in its own file and registers itself
// on the CLI here; main() only collects them. The callback stores the exit
// code in `exit_code` (0 ok, 2 bad input, 1 internal error or, for
// check and plan, an error finding).

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "thermoform/base/enum_names.hpp"

namespace thermoform::sim::cli {

/// An option whose value is one of Enum's names (base::enum_names), stored into `*target` (an Enum or
/// a std::optional<Enum>); the accepted names and the parse come from the enum's one table.
template <class Enum, class Target>
CLI::Option* add_enum_option(CLI::App* cmd, const std::string& name, Target* target, const std::string& help)
{
  std::vector<std::string> names;
  for (const auto& entry : enum_names(Enum{})) {
    names.emplace_back(entry.name);
  }
  return cmd
      ->add_option_function<std::string>(
          name, [target](const std::string& value) { *target = base::from_name<Enum>(value).value(); }, help)
      ->check(CLI::IsMember(names));
}

void add_plan_command(CLI::App& app, int& exit_code);
void add_bench_command(CLI::App& app, int& exit_code);
/// `check`: the geometric formability checks alone, DIR/formability.json (exit 1 on an error finding).
void add_check_command(CLI::App& app, int& exit_code);
/// `calibrate`: fit sigma0 and K from a forming over the truncated cone.
void add_calibrate_command(CLI::App& app, int& exit_code);
/// `calibration-mold`: write the printable truncated cone of Sec. 7.1.
void add_calibration_mold_command(CLI::App& app, int& exit_code);
/// `kit-plate`: write the fabrication kit's fixing plate for a machine.
void add_kit_plate_command(CLI::App& app, int& exit_code);

}  // namespace thermoform::sim::cli
