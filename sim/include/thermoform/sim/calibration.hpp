#pragma once
// Material calibration (Sec. 7 of the paper): fit the initial yield stress
// sigma0 and the hardening coefficient K from one physical forming over the
// truncated cone, by a grid search over full simulations.

#include <Eigen/Core>
#include <atomic>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"

namespace thermoform::sim {

/// One measured grid crossing: where it was on the flat sheet and where it ended up.
struct MeasuredPoint {
  Eigen::Vector2d sheet_mm = Eigen::Vector2d::Zero();  ///< flat sheet, machine frame x-y
  std::optional<Eigen::Vector3d> formed_mm;            ///< full position on the formed part (3D scan)
  std::optional<double> height_mm;                     ///< only the height above the bed (calipers)
};

/// The truncated cone the sheet was formed over (defaults: Sec. 7.1).
struct CalibrationCone {
  double height_mm = 30.0;
  double top_radius_mm = 10.0;
  double bottom_radius_mm = 20.0;
};

struct Measurements {
  std::string source;        ///< file the measurements came from
  std::string content_hash;  ///< hash of the file's canonical JSON, recorded in the fitted profile
  CalibrationCone cone;
  std::vector<MeasuredPoint> points;
};

/// Reads a measurement file (schema in docs/calibration.md). `working_half_extent_mm`
/// bounds the sheet positions (points off the clamped area are an error).
/// Throws InputError "file: field: problem" for every invalid entry.
[[nodiscard]] Measurements load_measurements(const std::filesystem::path& file,
                                             double working_half_extent_x_mm,
                                             double working_half_extent_y_mm);

/// One searched parameter: `count` values from min to max, linear or log spaced.
struct ParameterAxis {
  std::string name;  ///< "sigma0" or "K", used in error messages
  double min = 0.0;
  double max = 0.0;
  int count = 20;
  bool log_spacing = false;

  /// The values, ascending. Throws InputError when the axis is empty or invalid.
  [[nodiscard]] std::vector<double> values() const;
  /// Throws InputError naming the axis when min/max are not positive and finite,
  /// min > max, count < 1, or count > 1 with min == max.
  void validate() const;
};

struct CalibrationGrid {
  ParameterAxis sigma0{"sigma0", 100.0, 500.0, 20, false};
  ParameterAxis hardening{"K", 500.0, 2500.0, 20, false};
};

/// The simulated positions of the measured points for one parameter pair, in measurement order.
struct SimulatedPoints {
  bool ok = false;
  std::string failure;  ///< why the run failed, when !ok
  std::vector<Eigen::Vector3d> formed_mm;
};

/// Runs one full simulation. Must be safe to call from several threads at once.
using PointSimulator = std::function<SimulatedPoints(double sigma0_pa, double hardening_pa)>;

/// RMS distance in mm between simulated and measured points: full 3D where the
/// point has formed_mm, height difference where it only has height_mm.
[[nodiscard]] double rms_error_mm(const Measurements& measurements,
                                  const std::vector<Eigen::Vector3d>& simulated);

struct CalibrationRun {
  int round = 0;  ///< 0: the main grid, 1: the refinement round
  int i = 0;      ///< sigma0 index in that round's grid
  int j = 0;      ///< K index
  double sigma0_pa = 0.0;
  double hardening_pa = 0.0;
  bool ok = false;
  double rms_mm = 0.0;  ///< meaningful only when ok
  std::string failure;
  double seconds = 0.0;
};

/// Progress of a running search, reported after each finished run.
struct CalibrationProgress {
  int done = 0;   ///< runs finished in this round, including resumed ones
  int total = 0;  ///< runs in this round
  int round = 0;
  std::optional<CalibrationRun> best;  ///< best fit so far
  double eta_seconds = 0.0;            ///< estimate of the time left in this round
};

/// Append-only record of finished runs, so an interrupted search resumes without
/// redoing them. Each line is one JSON object; a torn last line is ignored.
class CalibrationJournal {
 public:
  /// Opens (creating) `path`. `settings_key` identifies the search (grid, measurement
  /// and base-profile hashes): resuming with other settings throws InputError.
  /// With `resume` false an existing journal is replaced.
  CalibrationJournal(std::filesystem::path path, std::string settings_key, bool resume);
  ~CalibrationJournal();
  CalibrationJournal(const CalibrationJournal&) = delete;
  CalibrationJournal& operator=(const CalibrationJournal&) = delete;

  /// Runs recorded so far (from a previous process when resuming).
  [[nodiscard]] const std::vector<CalibrationRun>& recorded() const { return recorded_; }
  /// Appends and flushes one run (thread-safe).
  void record(const CalibrationRun& run);

 private:
  std::filesystem::path path_;
  std::vector<CalibrationRun> recorded_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct CalibrationOptions {
  int threads = 0;  ///< 0: all cores
  bool refine = false;
  int refine_count = 0;  ///< values per axis in the refinement round, 0: same as the main grid
  std::function<void(const CalibrationProgress&)> on_progress;
  const std::atomic<bool>* cancel = nullptr;  ///< set to stop after the runs in flight
};

struct CalibrationResult {
  std::vector<CalibrationRun> runs;  ///< every run of every round, ordered by (round, i, j)
  std::optional<CalibrationRun> best;
  std::vector<CalibrationRun> neighbours;  ///< the best cell's grid neighbours (how sharp the minimum is)
  CalibrationGrid grid;                    ///< the main grid
  std::optional<CalibrationGrid> refined_grid;
  bool cancelled = false;
  /// (lowest neighbour RMS / best RMS) - 1: how much worse the next cells fit; NaN without neighbours.
  double minimum_contrast = std::numeric_limits<double>::quiet_NaN();
  /// Worst over best RMS across the main grid's successful runs (1: every cell fits the same).
  double grid_spread = std::numeric_limits<double>::quiet_NaN();
  /// The forming pins sigma0 and K down: every neighbour fits at least kDeterminedContrast worse.
  bool determined = false;
};

/// A fit counts as determined when every neighbouring cell's RMS error is at
/// least this fraction above the best cell's.
inline constexpr double kDeterminedContrast = 0.05;

/// The grid search, in parallel, resuming from and recording into `journal`
/// (may be null). Throws InputError for an invalid grid or fewer measured
/// points than fitted parameters, before any simulation runs.
[[nodiscard]] CalibrationResult run_calibration(const CalibrationGrid& grid, const Measurements& measurements,
                                                const PointSimulator& simulate,
                                                const CalibrationOptions& options,
                                                CalibrationJournal* journal);

/// The refinement grid around a cell: each axis spans the neighbouring values.
[[nodiscard]] CalibrationGrid refinement_grid(const CalibrationGrid& grid, int best_i, int best_j, int count);

/// Writes the RMS error over the main grid as a heat map with labelled axes,
/// a color bar and the best cell marked (PNG, atomically).
void write_error_map_png(const CalibrationResult& result, const std::filesystem::path& file);

/// A one-line summary: best sigma0, K, RMS error and the neighbours' errors.
[[nodiscard]] std::string calibration_summary_line(const CalibrationResult& result);

/// Writes the printable truncated cone of Sec. 7.1 as a binary STL in mm, placed for `machine`
/// (atomically). Throws InputError naming `path` when it cannot be written.
void write_calibration_mold(const std::filesystem::path& path, const MachineProfile& machine,
                            double height_mm, double top_radius_mm, double bottom_radius_mm, int segments);

}  // namespace thermoform::sim

namespace thermoform::sim {

/// Where flat-sheet points end up on a formed sheet: the rest triangle that
/// contains each point, and its barycentric weights, found once and reused
/// for every simulation of the same sheet mesh.
class SheetPointMap {
 public:
  /// Throws InputError when a point lies outside the sheet mesh.
  SheetPointMap(const SheetMesh& sheet, const std::vector<Eigen::Vector2d>& points_mm);
  /// The formed positions of the points (mm), in the order given.
  [[nodiscard]] std::vector<Eigen::Vector3d> formed(const Positions3& positions_mm) const;

 private:
  std::vector<Eigen::Vector3i> triangle_;
  std::vector<Eigen::Vector3d> weights_;
};

/// The calibration's simulator: the measured cone as a mold, built once (its
/// distance structure and the sheet mesh are shared by every run), and one
/// full loading + vacuum simulation per call with sigma0 and K replaced in
/// `base`. Thread-safe: each call has its own solver state.
[[nodiscard]] PointSimulator make_cone_point_simulator(const Measurements& measurements,
                                                       const MaterialProfile& base,
                                                       const MachineProfile& machine,
                                                       double max_triangle_area_mm2);

}  // namespace thermoform::sim
