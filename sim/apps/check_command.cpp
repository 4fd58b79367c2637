// thermoform-sim check MODEL --out DIR: the geometric formability checks alone (docs/formability.md).
#include <fmt/format.h>

#include <memory>
#include <string>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/formability.hpp"

#include "commands.hpp"

namespace thermoform::sim::cli {

namespace {

int run(const CheckRequest& request)
{
  try {
    const CheckReport report = run_check(request);
    for (const FormabilityFinding& f : report.findings) {
      fmt::print("{}: {}\n", base::name_of(f.severity), f.message);
    }
    if (const FormabilityFinding* worst = first_error(report.findings)) {
      fmt::print(stderr, "{}\n", worst->message);
      return 1;
    }
    fmt::print("{}: {} finding{} on {} triangles\n", report.json_path.string(), report.findings.size(),
               report.findings.size() == 1 ? "" : "s", report.mold_triangles);
    return 0;
  } catch (const InputError& e) {
    fmt::print(stderr, "{}\n", e.what());
    return 2;
  }
}

}  // namespace

void add_check_command(CLI::App& app, int& exit_code)
{
  auto request = std::make_shared<CheckRequest>();
  PlanOptions& options = request->options;
  CLI::App* cmd = app.add_subcommand(
      "check",
      "the geometric formability checks alone (fit, undercuts, draft): DIR/formability.json; exit 1 "
      "when a finding is an error");
  cmd->add_option("model", request->model_path, "the mold: STL, OBJ, PLY, OFF, glTF (.gltf, .glb) or 3MF")
      ->required();
  cmd->add_option("--machine", options.machine, "machine profile name or path")->capture_default_str();
  cmd->add_option("--material", options.material, "material profile name or path")->capture_default_str();
  cmd->add_option_function<std::string>(
      "--units", [&options](const std::string& v) { options.units = v; },
      "unit of the model's coordinates: mm, cm, m or in (default: the format's: mm; glTF m; 3MF its unit "
      "attribute)");
  cmd->add_option_function<double>(
      "--fit-mm", [&options](const double& v) { options.fit_mm = v; },
      "scale so the larger horizontal extent is this many mm");
  cmd->add_option_function<std::string>(
      "--up", [&options](const std::string& v) { options.up = v; },
      "the model's up axis: z or y (default: the format's, z; glTF y)");
  cmd->add_option("--config-dir", request->config_dir, "profile directory (default: the installed config)");
  cmd->add_option("--out", request->out_dir, "output directory")->required();
  cmd->callback([request, &exit_code] { exit_code = run(*request); });
}

}  // namespace thermoform::sim::cli
