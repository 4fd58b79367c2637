#pragma once
// The forming pipeline, wired once: the plan, the benchmark and the calibration all form a sheet over
// a mold through it, so the distance structure, the observers and the stages after forming are
// assembled in one place.

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"
#include "thermoform/sim/simulation_settings.hpp"

#include "distance/mold_distance.hpp"
#include "forming/simulation.hpp"
#include "pipeline/post_forming.hpp"

namespace thermoform::sim {

/// What every forming over one mold shares: the mold, its distance structure (the CGAL tree, built
/// once here and used by the simulation and the stages after it), the machine and the flat sheet.
/// Immutable once made; share it between threads.
struct FormingSetup {
  Mold mold;
  MachineProfile machine;
  SheetMesh sheet;
  std::unique_ptr<const MoldDistance> distance;
};

/// Meshes the machine's working area with triangles of at most `max_triangle_area_mm2` and builds
/// the mold's distance tree. Throws InputError for a bad area bound.
[[nodiscard]] std::shared_ptr<const FormingSetup> make_forming_setup(Mold mold, MachineProfile machine,
                                                                     double max_triangle_area_mm2);

/// One forming of a setup with one material: the simulation, then (when asked) the stages after it,
/// whose air-pocket tracker follows every step.
class PlanPipeline {
 public:
  /// With `post_forming`, resolves its texture now, so a bad one fails before the long work
  /// (InputError).
  PlanPipeline(std::shared_ptr<const FormingSetup> setup, MaterialProfile material,
               SimulationSettings settings, std::optional<PostFormingOptions> post_forming = std::nullopt);

  void set_progress(ProgressCallback progress) { progress_ = std::move(progress); }
  void set_cancel(const std::atomic<bool>* cancel) { cancel_ = cancel; }
  /// The simulation's Newton systems go to `observer` (Simulation::set_system_observer; not owned).
  void set_system_observer(SystemObserver* observer) { system_observer_ = observer; }

  /// Loading then vacuum. Throws Cancelled when the cancel flag turns true.
  [[nodiscard]] SimulationResult simulate() const;

  /// The stages after forming, writing their files into `dir`. Only with post_forming.
  [[nodiscard]] PostFormingResult write_post_forming(const std::filesystem::path& dir,
                                                     const SimulationResult& result);

  /// The pockets and vents of a simulate() result, no files (PostFormingStages::pockets_and_vents).
  /// Only with post_forming.
  [[nodiscard]] PostFormingResult pockets_and_vents(const SimulationResult& result);

  /// The stages after forming, or nullptr when not asked for.
  [[nodiscard]] PostFormingStages* post_forming() { return post_.get(); }

 private:
  std::shared_ptr<const FormingSetup> setup_;
  MaterialProfile material_;
  SimulationSettings settings_;
  std::unique_ptr<PostFormingStages> post_;
  ProgressCallback progress_;
  const std::atomic<bool>* cancel_ = nullptr;
  SystemObserver* system_observer_ = nullptr;
};

}  // namespace thermoform::sim
