#pragma once
// Air pockets (Sec. 5.1-5.2): regions of the sheet cut off from the pump by
// loops of attached edges, tracked step by step as a forest of pockets that
// form (roots), split (internal nodes) and close (leaves).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"

#include "distance/collision_target.hpp"
#include "forming/step_observer.hpp"

namespace thermoform::sim {

/// One pocket of the forest. Its region is a set of sheet triangles; the
/// volume is that enclosed by the region at birth and the same region at death.
struct AirPocket {
  int id = 0;
  int parent = -1;
  std::vector<int> children;
  int birth_step = 0;
  int death_step = -1;         ///< step it closed or split at, -1: still open when forming ended
  bool closed = false;         ///< true: died as a leaf (all its vertices attached)
  double volume_mm3 = 0.0;     ///< own volume, between R^birth and R^death
  std::vector<int> triangles;  ///< sheet triangles of the region at birth
  /// Formed positions of the region's vertices at birth (rows match `region_vertices`). A root
  /// pocket seals during its birth step, so its free vertices are taken where they were when that
  /// step began (its attached rim where it attached); a child starts where its parent split.
  std::vector<int> region_vertices;
  Positions3 birth_positions_mm;
  int last_vertex = -1;  ///< leaves: the sheet vertex that attached last (where a vent goes)
  /// Leaves: centroid of the final positions of the vertices that attached in
  /// the closing step (on a grid several close at once around the deepest point).
  Eigen::Vector3d closing_point_mm = Eigen::Vector3d::Zero();
  /// Largest signed distance to the mold of the region's vertices at birth
  /// (mm; filled by measure_pocket_gaps, 0 before): how high the trapped air stands.
  double birth_gap_mm = 0.0;
  // Filled by merge_small_pockets():
  double merged_volume_mm3 = 0.0;  ///< own volume plus that of the pockets merged into it
  double subtree_gap_mm = 0.0;     ///< max birth_gap_mm over this pocket and its descendants
  bool kept = false;               ///< survives merging (false: merged into its parent or dropped)
  bool dropped = false;            ///< part of a whole tree below the threshold
  int vent_vertex = -1;            ///< kept pockets without kept children: vertex the vent goes under
  Eigen::Vector3d vent_point_mm = Eigen::Vector3d::Zero();  ///< ... and the closing point it stands for
  bool plate_vented = false;  ///< vented through the fixing plate (see mark_plate_vented)
};

/// The forest of all pockets seen during the vacuum stage.
struct AirPocketForest {
  std::vector<AirPocket> pockets;  ///< index == id
  int raw_count() const { return static_cast<int>(pockets.size()); }
  /// Kept pockets that need venting: no kept children, not dropped.
  [[nodiscard]] std::vector<int> vent_leaves() const;
  [[nodiscard]] int kept_count() const;
};

/// Follows the vacuum stage and builds the air-pocket forest. The weak dual
/// graph of the sheet (triangles linked across edges that are not attached)
/// is split into components each step; only the components that lost an edge
/// in this step are re-scanned, so a step costs O(size of the touched
/// components), a breadth-first search over at most all triangles.
class AirPocketTracker : public StepObserver {
 public:
  /// `sheet` must outlive the tracker. Triangles on the sheet's open boundary
  /// (the clamped edge of the clip) are the pump side.
  explicit AirPocketTracker(const SheetMesh& sheet);

  /// Observes one step; loading steps only record the positions (the pump is not on).
  void on_step(const StepState& state) override;

  /// The forest so far: pockets still open are leaves with death_step -1 and
  /// a volume between their birth region and `final_positions_mm`.
  [[nodiscard]] AirPocketForest forest(const Positions3& final_positions_mm) const;

  /// Seconds spent in on_step, for the plan's stage times.
  [[nodiscard]] double seconds() const { return seconds_; }

 private:
  struct Edge {
    int v0, v1;
    int t0, t1;  ///< t1 == -1 on the sheet boundary
  };
  void rescan(const std::vector<int>& labels, const StepState& state);
  void birth(const std::vector<int>& component, int parent, const StepState& state);
  void death(int id, bool closed, const StepState& state);
  void choose_last_vertex(AirPocket& pocket, const Positions3& positions,
                          const std::vector<int>& attached) const;

  const SheetMesh& sheet_;
  std::vector<Edge> edges_;
  std::vector<std::vector<int>> triangle_edges_;
  std::vector<std::vector<int>> vertex_edges_;
  std::vector<char> boundary_triangle_;
  /// Component label per triangle: -2 fully attached, -1 pump side, >= 0 pocket id.
  std::vector<int> label_;
  /// Current triangles per label: [0] the pump side, [id + 1] pocket id.
  std::vector<std::vector<int>> members_;
  std::vector<AirPocket> pockets_;
  std::vector<int> attached_;  ///< attached_step as of the last step seen
  Positions3 step_start_mm_;   ///< positions after the previous step (empty before the first one)
  std::vector<int> visit_;     ///< BFS epoch per triangle
  int epoch_ = 0;
  bool started_ = false;
  double seconds_ = 0.0;
};

/// Volume enclosed by triangles `triangles` of `sheet` at positions `a` and
/// the same triangles, reversed, at positions `b` (mm^3, >= 0). The two must
/// agree on the region's boundary (attached vertices do not move).
[[nodiscard]] double region_volume_mm3(const Triangles& sheet_triangles, const std::vector<int>& triangles,
                                       const Positions3& a, const Positions3& b);

/// Marks the pockets the fixing plate vents (Sec. 6.2: its holes are vacuum
/// holes), so they need no vent in the model. A pocket is plate-vented when
/// (a) a point of the machine's hole grid (pitch `plate_hole_pitch_mm`,
/// centred on x = y = 0) lies under its region's formed triangles at birth
/// (x-y projection) and the bed is exposed there (the nearest surface just
/// above the hole is the bed, not the mold), or (b) its floor reaches the
/// bed: a vertex of its region ends up on the bed (nearest surface at its
/// final position is the bed). Air under a sheet lying on the plate reaches
/// the plate's holes, and such pockets sit at the model's foot, which is
/// trimmed off after forming (Sec. 6.3).
void mark_plate_vented(AirPocketForest& forest, const Triangles& sheet_triangles,
                       const Positions3& final_positions_mm, double plate_hole_pitch_mm,
                       double working_area_x_mm, double working_area_y_mm, const CollisionTarget& target);

/// Fills each pocket's birth_gap_mm: the largest signed distance from `target`
/// (mold or bed) of its region's vertices at birth.
void measure_pocket_gaps(AirPocketForest& forest, const CollisionTarget& target);

/// The gap below which a pocket is a discretization sliver rather than
/// trapped air: 1.5 h0 (mm) for a sheet of thickness `thickness_mm`. The
/// mid-surface rests h0/2 above the mold, so this allows one thickness of
/// air between a flat sheet facet and a curved mold (docs/pattern.md).
[[nodiscard]] double sliver_gap_mm(double thickness_mm);

/// Sec. 5.2: merges pockets below `threshold_mm3` into their parents, bottom
/// up, and drops whole trees whose total stays below it; fills `kept`,
/// `dropped`, `merged_volume_mm3`, `subtree_gap_mm` and `vent_vertex`. A
/// pocket (with its descendants) whose largest birth gap stays below
/// `min_gap_mm` counts as below the threshold whatever its volume: a sliver
/// between a sheet facet and the mold, not air (call measure_pocket_gaps
/// first; 0 turns this off). Throws InputError if either bound is negative.
void merge_small_pockets(AirPocketForest& forest, double threshold_mm3, double min_gap_mm = 0.0);

/// Writes the forest as JSON (nodes, parent/children, birth/death step,
/// volumes, merged or kept) to `path`, via a temporary file.
void write_air_pockets_json(const std::string& path, const AirPocketForest& forest, double threshold_mm3);

}  // namespace thermoform::sim
