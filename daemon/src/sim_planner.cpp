#include "thermoform/daemon_core/sim_planner.hpp"

#include <stdexcept>

#include "thermoform/sim/profile_loader.hpp"

namespace thermoform::daemon_core {

SimPlanner::SimPlanner(std::filesystem::path profiles_dir) : profiles_dir_(std::move(profiles_dir)) {}

MaterialInfo SimPlanner::material(const std::string& name)
{
  const auto profile = sim::resolve_material(name, profiles_dir_);
  return MaterialInfo{profile.content_hash, HeatRecipe{profile.heat_seconds, profile.transfer_limit_seconds,
                                                       profile.vacuum_hold_seconds}};
}

PlanOutcome SimPlanner::plan(const JobRecord& job, const std::filesystem::path&,
                             const std::function<void(double, const std::string&)>&, const std::atomic<bool>&)
{
  (void)sim::resolve_machine(job.spec.machine, profiles_dir_);
  throw std::runtime_error("this build has no thermoform::sim::run_plan yet (branch sim-core not merged)");
}

}  // namespace thermoform::daemon_core
