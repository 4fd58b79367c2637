#pragma once
// The planning backend over thermoform::sim: material profiles from the profiles directory.

#include <filesystem>

#include "thermoform/daemon_core/daemon.hpp"

namespace thermoform::daemon_core {

class SimPlanner final : public PlanningBackend {
 public:
  /// Profiles are read from profiles_dir/materials and profiles_dir/machines.
  explicit SimPlanner(std::filesystem::path profiles_dir);
  /// The material profile as it is on disk now (its content hash and heat recipe). Throws sim::InputError.
  [[nodiscard]] MaterialInfo material(const std::string& name) override;
  /// Every profiles_dir/materials/*.json and profiles_dir/machines/*.json, loaded as a job would.
  [[nodiscard]] ProfileCatalog profiles() override;
  /// Checks the job's plan options and machine profile (at submit time). Throws sim::InputError.
  void check_plan_options(const JobRecord& job) override;
  /// Runs the simulation for the job and writes its outputs to out_dir.
  [[nodiscard]] PlanOutcome plan(const JobRecord& job, const std::filesystem::path& out_dir,
                                 const std::function<void(double, const std::string&)>& progress,
                                 const std::atomic<bool>& cancel) override;

 private:
  std::filesystem::path profiles_dir_;
};

}  // namespace thermoform::daemon_core
