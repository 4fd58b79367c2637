// The forming simulation on a small machine and an analytic mold (fast).
#include "forming/simulation.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "mesh/sheet_mesher.hpp"
#include "support/analytic_targets.hpp"

namespace thermoform::sim {
namespace {

MachineProfile small_machine()
{
  MachineProfile m;
  m.name = "test-small";
  m.working_area_x_mm = 40.0;
  m.working_area_y_mm = 40.0;
  m.sheet_start_height_mm = 20.0;
  return m;
}

// Records what an observer is promised: steps in order, newly attached
// vertices carry this step in attached_step.
class Recorder : public StepObserver {
 public:
  void on_step(const StepState& state) override
  {
    steps.push_back(state.step);
    stages.push_back(state.stage);
    pressures.push_back(state.pressure_pa);
    for (int v : state.newly_attached) {
      if (state.attached_step[static_cast<std::size_t>(v)] != state.step) {
        ++inconsistent;
      }
    }
    newly_total += static_cast<int>(state.newly_attached.size());
  }
  std::vector<int> steps;
  std::vector<Stage> stages;
  std::vector<double> pressures;
  int newly_total = 0;
  int inconsistent = 0;
};

struct SmallRun {
  SimulationResult result;
  Recorder recorder;
};

SmallRun run_small(MoldSurface surface, int threads = 2)
{
  testing::TruncatedConeTarget cone(8.0, 4.0, 7.0);
  MaterialProfile material;
  material.surface = surface;
  SimulationSettings settings;
  settings.threads = threads;
  SmallRun run;
  Simulation sim(make_sheet_mesh(40.0, 40.0, 4.0), cone, material, small_machine(), settings);
  sim.add_observer(&run.recorder);
  run.result = sim.run();
  return run;
}

TEST(Simulation, SmallConeFormsAndObserversSeeEveryStepInOrder)
{
  const SmallRun run = run_small(MoldSurface::smooth);
  const SimulationResult& r = run.result;
  EXPECT_GT(r.loading.steps, 0);
  EXPECT_GT(r.vacuum.steps, 0);
  EXPECT_GT(r.attached_fraction, 0.9);
  ASSERT_EQ(static_cast<int>(run.recorder.steps.size()), r.loading.steps + r.vacuum.steps);
  EXPECT_TRUE(std::is_sorted(run.recorder.steps.begin(), run.recorder.steps.end()));
  EXPECT_EQ(std::adjacent_find(run.recorder.steps.begin(), run.recorder.steps.end()),
            run.recorder.steps.end());
  EXPECT_EQ(run.recorder.stages.front(), Stage::loading);
  EXPECT_EQ(run.recorder.stages.back(), Stage::vacuum);
  EXPECT_TRUE(std::is_sorted(run.recorder.pressures.begin(), run.recorder.pressures.end()));
  EXPECT_EQ(run.recorder.inconsistent, 0);
  const int attached = static_cast<int>(std::count_if(
      r.formed.attached_step.begin(), r.formed.attached_step.end(), [](int s) { return s >= 0; }));
  EXPECT_EQ(run.recorder.newly_total, attached);
  // Every attached vertex sits at h0/2 from the mold (or the bed), never inside.
  testing::TruncatedConeTarget cone(8.0, 4.0, 7.0);
  for (Eigen::Index v = 0; v < r.formed.positions_mm.rows(); ++v) {
    if (r.formed.attached_step[static_cast<std::size_t>(v)] >= 0) {
      const double d = cone.nearest(r.formed.positions_mm.row(v).transpose()).signed_distance_mm;
      EXPECT_GT(d, 0.0) << "vertex " << v;
      EXPECT_LT(d, 0.5 + 1e-6) << "vertex " << v;
    }
  }
  // Volume conservation per triangle.
  for (Eigen::Index t = 0; t < r.formed.area_ratio.size(); ++t) {
    EXPECT_NEAR(r.formed.area_ratio[t] * r.formed.thickness_mm[t], 1.0, 1e-12);
  }
  EXPECT_GT(r.max_area_ratio, 1.0);
  EXPECT_LT(r.min_thickness_mm, 1.0);
}

TEST(Simulation, SameInputSameOutputWhateverTheThreadCount)
{
  const SmallRun one = run_small(MoldSurface::smooth, 1);
  const SmallRun two = run_small(MoldSurface::smooth, 2);
  const SmallRun again = run_small(MoldSurface::smooth, 2);
  EXPECT_TRUE(two.result.formed.positions_mm == again.result.formed.positions_mm);
  EXPECT_TRUE(one.result.formed.positions_mm == two.result.formed.positions_mm);
  EXPECT_EQ(one.result.formed.attached_step, two.result.formed.attached_step);
  EXPECT_EQ(one.result.vacuum.newton_iterations, two.result.vacuum.newton_iterations);
  // The plastic updates' work is counted over the threads' pieces, the same whatever their number:
  // fewer than 12 stresses per triangle and step (a bisection took about 30 for each yielding one).
  EXPECT_EQ(one.result.plastic_stress_evaluations, two.result.plastic_stress_evaluations);
  const long long triangle_steps = static_cast<long long>(one.result.formed.area_ratio.size()) *
                                   (one.result.loading.steps + one.result.vacuum.steps);
  EXPECT_GT(one.result.plastic_stress_evaluations, 0);
  EXPECT_LT(one.result.plastic_stress_evaluations, 12 * triangle_steps);
}

TEST(Simulation, RoughSurfaceSticksDuringLoading)
{
  const SmallRun rough = run_small(MoldSurface::rough);
  const int loading_steps = rough.result.loading.steps;
  const int during_loading = static_cast<int>(
      std::count_if(rough.result.formed.attached_step.begin(), rough.result.formed.attached_step.end(),
                    [&](int s) { return s >= 0 && s <= loading_steps; }));
  EXPECT_GT(during_loading, 0);
  EXPECT_GT(rough.result.attached_fraction, 0.9);
}

TEST(Simulation, CancelFlagStopsTheRun)
{
  testing::TruncatedConeTarget cone(8.0, 4.0, 7.0);
  Simulation sim(make_sheet_mesh(40.0, 40.0, 4.0), cone, MaterialProfile{}, small_machine());
  std::atomic<bool> cancel{false};
  sim.set_cancel(&cancel);
  int calls = 0;
  sim.set_progress([&](double fraction, std::string_view stage) {
    EXPECT_GE(fraction, 0.0);
    EXPECT_LE(fraction, 1.0);
    EXPECT_TRUE(stage == "loading" || stage == "vacuum");
    if (++calls == 3) {
      cancel = true;
    }
  });
  EXPECT_THROW(sim.run(), Cancelled);
  EXPECT_GE(calls, 3);
}

}  // namespace
}  // namespace thermoform::sim
