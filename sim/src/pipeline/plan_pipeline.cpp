#include "pipeline/plan_pipeline.hpp"

#include "mesh/sheet_mesher.hpp"

namespace thermoform::sim {

std::shared_ptr<const FormingSetup> make_forming_setup(Mold mold, MachineProfile machine,
                                                       double max_triangle_area_mm2)
{
  auto setup = std::make_shared<FormingSetup>();
  setup->sheet = make_sheet_mesh(machine.working_area_x_mm, machine.working_area_y_mm, max_triangle_area_mm2);
  setup->mold = std::move(mold);
  setup->machine = std::move(machine);
  setup->distance = std::make_unique<const MoldDistance>(setup->mold);
  return setup;
}

PlanPipeline::PlanPipeline(std::shared_ptr<const FormingSetup> setup, MaterialProfile material,
                           SimulationSettings settings, std::optional<PostFormingOptions> post_forming)
    : setup_(std::move(setup)), material_(std::move(material)), settings_(settings)
{
  if (post_forming) {
    post_ = std::make_unique<PostFormingStages>(setup_->sheet, std::move(*post_forming));
    (void)post_->texture(setup_->mold);
  }
}

SimulationResult PlanPipeline::simulate() const
{
  Simulation simulation(setup_->sheet, *setup_->distance, material_, setup_->machine, settings_);
  if (post_) {
    simulation.add_observer(&post_->observer());
  }
  simulation.set_progress(progress_);
  simulation.set_cancel(cancel_);
  simulation.set_system_observer(system_observer_);
  return simulation.run();
}

PostFormingResult PlanPipeline::write_post_forming(const std::filesystem::path& dir,
                                                   const SimulationResult& result)
{
  return post_->write(dir, setup_->mold, *setup_->distance, result.formed, setup_->machine, material_);
}

PostFormingResult PlanPipeline::pockets_and_vents(const SimulationResult& result)
{
  return post_->pockets_and_vents(setup_->mold, *setup_->distance, result.formed, setup_->machine, material_);
}

}  // namespace thermoform::sim
