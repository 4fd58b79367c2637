#include "support/small_machine.hpp"

#include <fstream>

#include "support/sim_cli.hpp"

namespace thermoform::sim::testing {

std::filesystem::path write_small_machine_config(const test_meshes::TempDir& dir)
{
  dir.write("config/machines/test-small.json", R"({
  "schema": 1, "name": "test-small",
  "working_area_x_mm": 40.0, "working_area_y_mm": 40.0, "sheet_x_mm": 50.0, "sheet_y_mm": 50.0,
  "sheet_start_height_mm": 20.0, "max_draw_depth_mm": 15.0, "max_pressure_pa": 80000.0,
  "plate_hole_pitch_mm": 10.0, "plate_hole_diameter_mm": 2.0, "vent_opening_mm": 1.0,
  "vent_channel_mm": 3.0, "vent_channel_depth_mm": 3.0, "vent_flow_cm3_per_s": 100.0
})");
  const std::filesystem::path config = dir.path() / "config";
  std::filesystem::copy(std::filesystem::path(THERMOFORM_SOURCE_DIR) / "config" / "materials",
                        config / "materials");
  return config;
}

SmallPlan plan_on_small_machine(const std::filesystem::path& config, const std::filesystem::path& model,
                                const std::filesystem::path& out)
{
  const CliRun run =
      run_sim_cli("plan " + model.string() + " --machine test-small --config-dir " + config.string() +
                  " --max-triangle-area 4 --dpi 50 --no-kit --quiet --out " + out.string());
  SmallPlan plan{run.exit_code, run.output, nullptr};
  if (run.exit_code == 0) {
    std::ifstream in(out / "summary.json");
    plan.summary = nlohmann::json::parse(in);
  }
  return plan;
}

}  // namespace thermoform::sim::testing
