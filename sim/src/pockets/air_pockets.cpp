#include "pockets/air_pockets.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <utility>

#include "thermoform/sim/errors.hpp"

#include "output/output_file.hpp"

namespace thermoform::sim {
namespace {

constexpr int kFullyAttached = -2;
constexpr int kPump = -1;

double signed_volume_sum(const Triangles& tris, const std::vector<int>& region, const Eigen::Vector3d& origin,
                         const auto& position)
{
  double sum = 0.0;
  for (int t : region) {
    const Eigen::Vector3d p0 = position(tris(t, 0)) - origin;
    const Eigen::Vector3d p1 = position(tris(t, 1)) - origin;
    const Eigen::Vector3d p2 = position(tris(t, 2)) - origin;
    sum += p0.dot(p1.cross(p2));
  }
  return sum / 6.0;
}

}  // namespace

double region_volume_mm3(const Triangles& sheet_triangles, const std::vector<int>& triangles,
                         const Positions3& a, const Positions3& b)
{
  if (triangles.empty()) {
    return 0.0;
  }
  // A common origin near the region keeps the cancellation of the two sums small.
  const Eigen::Vector3d origin = a.row(sheet_triangles(triangles.front(), 0)).transpose();
  const double top = signed_volume_sum(sheet_triangles, triangles, origin,
                                       [&](int v) -> Eigen::Vector3d { return a.row(v).transpose(); });
  const double bottom = signed_volume_sum(sheet_triangles, triangles, origin,
                                          [&](int v) -> Eigen::Vector3d { return b.row(v).transpose(); });
  return std::abs(top - bottom);
}

AirPocketTracker::AirPocketTracker(const SheetMesh& sheet) : sheet_(sheet)
{
  const Triangles& tris = sheet.triangles;
  const auto n_tris = static_cast<int>(tris.rows());
  const auto n_verts = static_cast<int>(sheet.rest_mm.rows());
  std::map<std::pair<int, int>, int> index;
  triangle_edges_.assign(n_tris, {});
  vertex_edges_.assign(n_verts, {});
  for (int t = 0; t < n_tris; ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = tris(t, k);
      const int b = tris(t, (k + 1) % 3);
      const auto key = std::minmax(a, b);
      auto [it, inserted] = index.try_emplace(key, static_cast<int>(edges_.size()));
      if (inserted) {
        edges_.push_back({key.first, key.second, t, -1});
        vertex_edges_[a].push_back(it->second);
        vertex_edges_[b].push_back(it->second);
      } else {
        edges_[it->second].t1 = t;
      }
      triangle_edges_[t].push_back(it->second);
    }
  }
  boundary_triangle_.assign(n_tris, 0);
  for (const Edge& e : edges_) {
    if (e.t1 < 0) {
      boundary_triangle_[e.t0] = 1;
    }
  }
  label_.assign(n_tris, kPump);
  members_.assign(1, {});
  members_[0].resize(n_tris);
  for (int t = 0; t < n_tris; ++t) {
    members_[0][t] = t;
  }
  attached_.assign(n_verts, -1);
  visit_.assign(n_tris, 0);
}

void AirPocketTracker::on_step(const StepState& state)
{
  const auto start = std::chrono::steady_clock::now();
  if (state.stage != Stage::vacuum) {
    step_start_mm_ = state.positions_mm;
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return;
  }
  attached_ = state.attached_step;
  std::vector<int> dirty;
  if (!started_) {
    // Whatever attached while loading counts from the first pumped step on.
    started_ = true;
    dirty.push_back(kPump);
  } else {
    for (int v : state.newly_attached) {
      for (int e : vertex_edges_[v]) {
        const Edge& edge = edges_[e];
        if (attached_[edge.v0] >= 0 && attached_[edge.v1] >= 0) {
          for (int t : {edge.t0, edge.t1}) {
            if (t >= 0 && label_[t] != kFullyAttached) {
              dirty.push_back(label_[t]);
            }
          }
        }
      }
    }
    std::sort(dirty.begin(), dirty.end());
    dirty.erase(std::unique(dirty.begin(), dirty.end()), dirty.end());
  }
  if (!dirty.empty()) {
    rescan(dirty, state);
  }
  step_start_mm_ = state.positions_mm;
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void AirPocketTracker::rescan(const std::vector<int>& labels, const StepState& state)
{
  const Triangles& tris = sheet_.triangles;
  auto has_free_vertex = [&](int t) {
    return attached_[tris(t, 0)] < 0 || attached_[tris(t, 1)] < 0 || attached_[tris(t, 2)] < 0;
  };
  for (int label : labels) {
    ++epoch_;
    const std::vector<int> old_members = std::move(members_[label + 1]);
    members_[label + 1].clear();
    std::vector<std::vector<int>> components;
    std::vector<char> reaches_pump;
    std::vector<int> queue;
    for (int seed : old_members) {
      if (visit_[seed] == epoch_) {
        continue;
      }
      if (!has_free_vertex(seed)) {
        label_[seed] = kFullyAttached;
        visit_[seed] = epoch_;
        continue;
      }
      queue.assign(1, seed);
      visit_[seed] = epoch_;
      bool pump = false;
      for (std::size_t head = 0; head < queue.size(); ++head) {
        const int t = queue[head];
        pump = pump || boundary_triangle_[t] != 0;
        for (int e : triangle_edges_[t]) {
          const Edge& edge = edges_[e];
          if (edge.t1 < 0 || (attached_[edge.v0] >= 0 && attached_[edge.v1] >= 0)) {
            continue;  // the clip boundary, or an attached edge that air cannot pass
          }
          const int other = edge.t0 == t ? edge.t1 : edge.t0;
          if (visit_[other] != epoch_) {
            visit_[other] = epoch_;
            queue.push_back(other);
          }
        }
      }
      components.push_back(queue);
      reaches_pump.push_back(pump ? 1 : 0);
    }
    if (label == kPump) {
      for (std::size_t c = 0; c < components.size(); ++c) {
        if (reaches_pump[c] != 0) {
          members_[0].insert(members_[0].end(), components[c].begin(), components[c].end());
        } else {
          birth(components[c], -1, state);
        }
      }
      continue;
    }
    if (components.size() == 1) {
      members_[label + 1] = std::move(components.front());
      continue;
    }
    death(label, components.empty(), state);
    for (const auto& component : components) {
      birth(component, label, state);
    }
  }
}

void AirPocketTracker::birth(const std::vector<int>& component, int parent, const StepState& state)
{
  AirPocket pocket;
  pocket.id = static_cast<int>(pockets_.size());
  pocket.parent = parent;
  pocket.birth_step = state.step;
  pocket.triangles = component;
  for (int t : component) {
    for (int k = 0; k < 3; ++k) {
      pocket.region_vertices.push_back(sheet_.triangles(t, k));
    }
  }
  std::sort(pocket.region_vertices.begin(), pocket.region_vertices.end());
  pocket.region_vertices.erase(std::unique(pocket.region_vertices.begin(), pocket.region_vertices.end()),
                               pocket.region_vertices.end());
  pocket.birth_positions_mm.resize(static_cast<Eigen::Index>(pocket.region_vertices.size()), 3);
  // A root sealed during this step: the air it holds is what lay under its free vertices when the
  // step began (on the first pumped step the rim is held before the solve, so exactly then). Taking
  // the end of the step lost the air pressed out during it (the first step at 20 Pa alone sags a
  // sheet over a dent by 0.4 mm). The attached rim stays at its attach points so R^birth and R^death
  // share their boundary. A child's region starts where its parent's ended: at this step's end.
  const bool from_step_start = parent < 0 && step_start_mm_.rows() == state.positions_mm.rows();
  for (std::size_t i = 0; i < pocket.region_vertices.size(); ++i) {
    const int v = pocket.region_vertices[i];
    const bool free = attached_[static_cast<std::size_t>(v)] < 0;
    const Positions3& source = from_step_start && free ? step_start_mm_ : state.positions_mm;
    pocket.birth_positions_mm.row(static_cast<Eigen::Index>(i)) = source.row(v);
  }
  if (parent >= 0) {
    pockets_[parent].children.push_back(pocket.id);
  }
  for (int t : component) {
    label_[t] = pocket.id;
  }
  members_.push_back(component);
  pockets_.push_back(std::move(pocket));
}

namespace {

double pocket_volume(const AirPocket& pocket, const Triangles& tris, const Positions3& now)
{
  // Birth positions are stored for the region only; expand them to the rows the formula reads.
  Positions3 birth = now;
  for (std::size_t i = 0; i < pocket.region_vertices.size(); ++i) {
    birth.row(pocket.region_vertices[i]) = pocket.birth_positions_mm.row(static_cast<Eigen::Index>(i));
  }
  return region_volume_mm3(tris, pocket.triangles, birth, now);
}

}  // namespace

void AirPocketTracker::choose_last_vertex(AirPocket& pocket, const Positions3& positions,
                                          const std::vector<int>& attached) const
{
  // The latest to attach; among equals (one step attaches several) the one that
  // travelled farthest from the birth region, i.e. the bottom of the pocket.
  // A pocket still open takes its free vertex that travelled farthest.
  int best = -1;
  int best_step = -2;
  double best_travel = -1.0;
  for (std::size_t i = 0; i < pocket.region_vertices.size(); ++i) {
    const int v = pocket.region_vertices[i];
    const int step = attached[v] < 0 ? std::numeric_limits<int>::max() : attached[v];
    const double travel =
        (positions.row(v) - pocket.birth_positions_mm.row(static_cast<Eigen::Index>(i))).squaredNorm();
    if (step > best_step || (step == best_step && travel > best_travel)) {
      best = v;
      best_step = step;
      best_travel = travel;
    }
  }
  pocket.last_vertex = best;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  for (int v : pocket.region_vertices) {
    const int step = attached[v] < 0 ? std::numeric_limits<int>::max() : attached[v];
    if (step == best_step) {
      sum += positions.row(v).transpose();
      ++count;
    }
  }
  pocket.closing_point_mm = best_step == std::numeric_limits<int>::max() || count == 0
                                ? Eigen::Vector3d(positions.row(best).transpose())
                                : Eigen::Vector3d(sum / count);
}

void AirPocketTracker::death(int id, bool closed, const StepState& state)
{
  AirPocket& pocket = pockets_[id];
  pocket.death_step = state.step;
  pocket.closed = closed;
  pocket.volume_mm3 = pocket_volume(pocket, sheet_.triangles, state.positions_mm);
  if (closed) {
    choose_last_vertex(pocket, state.positions_mm, attached_);
  }
}

AirPocketForest AirPocketTracker::forest(const Positions3& final_positions_mm) const
{
  AirPocketForest result;
  result.pockets = pockets_;
  for (AirPocket& pocket : result.pockets) {
    if (pocket.death_step < 0) {
      pocket.volume_mm3 = pocket_volume(pocket, sheet_.triangles, final_positions_mm);
      choose_last_vertex(pocket, final_positions_mm, attached_);
    }
  }
  return result;
}

std::vector<int> AirPocketForest::vent_leaves() const
{
  std::vector<int> leaves;
  for (const AirPocket& pocket : pockets) {
    if (!pocket.kept) {
      continue;
    }
    const bool kept_child =
        std::any_of(pocket.children.begin(), pocket.children.end(), [&](int c) { return pockets[c].kept; });
    if (!kept_child) {
      leaves.push_back(pocket.id);
    }
  }
  return leaves;
}

int AirPocketForest::kept_count() const
{
  return static_cast<int>(
      std::count_if(pockets.begin(), pockets.end(), [](const AirPocket& p) { return p.kept; }));
}

void mark_plate_vented(AirPocketForest& forest, const Triangles& sheet_triangles,
                       const Positions3& final_positions_mm, double plate_hole_pitch_mm,
                       double working_area_x_mm, double working_area_y_mm, const CollisionTarget& target)
{
  for (AirPocket& pocket : forest.pockets) {
    for (int v : pocket.region_vertices) {
      if (target.nearest(final_positions_mm.row(v).transpose()).mold_face < 0) {
        pocket.plate_vented = true;
        break;
      }
    }
  }
  if (plate_hole_pitch_mm <= 0.0) {
    return;
  }
  // Just above the bed: inside the mold's footprint this point is inside the mold.
  constexpr double kProbeHeightMm = 0.05;
  const int nx = static_cast<int>(std::floor(working_area_x_mm / 2.0 / plate_hole_pitch_mm));
  const int ny = static_cast<int>(std::floor(working_area_y_mm / 2.0 / plate_hole_pitch_mm));
  std::map<std::pair<int, int>, bool> exposed;
  auto hole_exposed = [&](int i, int j) {
    auto [it, inserted] = exposed.try_emplace({i, j}, false);
    if (inserted) {
      const SurfaceSample s =
          target.nearest(Eigen::Vector3d(i * plate_hole_pitch_mm, j * plate_hole_pitch_mm, kProbeHeightMm));
      it->second = s.mold_face < 0 && s.signed_distance_mm > 0.0;
    }
    return it->second;
  };
  for (AirPocket& pocket : forest.pockets) {
    if (pocket.plate_vented) {
      continue;
    }
    std::map<int, Eigen::Index> row;
    for (std::size_t i = 0; i < pocket.region_vertices.size(); ++i) {
      row[pocket.region_vertices[i]] = static_cast<Eigen::Index>(i);
    }
    for (int t : pocket.triangles) {
      Eigen::Vector2d p[3];
      for (int k = 0; k < 3; ++k) {
        p[k] = pocket.birth_positions_mm.row(row.at(sheet_triangles(t, k))).head<2>().transpose();
      }
      const Eigen::Vector2d lo = p[0].cwiseMin(p[1]).cwiseMin(p[2]);
      const Eigen::Vector2d hi = p[0].cwiseMax(p[1]).cwiseMax(p[2]);
      const int i0 = std::max(-nx, static_cast<int>(std::ceil(lo.x() / plate_hole_pitch_mm)));
      const int i1 = std::min(nx, static_cast<int>(std::floor(hi.x() / plate_hole_pitch_mm)));
      const int j0 = std::max(-ny, static_cast<int>(std::ceil(lo.y() / plate_hole_pitch_mm)));
      const int j1 = std::min(ny, static_cast<int>(std::floor(hi.y() / plate_hole_pitch_mm)));
      for (int i = i0; i <= i1 && !pocket.plate_vented; ++i) {
        for (int j = j0; j <= j1 && !pocket.plate_vented; ++j) {
          const Eigen::Vector2d q(i * plate_hole_pitch_mm, j * plate_hole_pitch_mm);
          auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
            return a.x() * b.y() - a.y() * b.x();
          };
          const double d0 = cross(p[1] - p[0], q - p[0]);
          const double d1 = cross(p[2] - p[1], q - p[1]);
          const double d2 = cross(p[0] - p[2], q - p[2]);
          const bool inside = (d0 >= 0 && d1 >= 0 && d2 >= 0) || (d0 <= 0 && d1 <= 0 && d2 <= 0);
          if (inside && hole_exposed(i, j)) {
            pocket.plate_vented = true;
          }
        }
      }
      if (pocket.plate_vented) {
        break;
      }
    }
  }
}

namespace {

bool below_bounds(const AirPocket& pocket, double threshold_mm3, double min_gap_mm)
{
  return pocket.merged_volume_mm3 < threshold_mm3 || pocket.subtree_gap_mm < min_gap_mm;
}

// Post-order: a pocket's children are settled before the pocket itself.
void merge_subtree(AirPocketForest& forest, int id, double threshold_mm3, double min_gap_mm)
{
  AirPocket& pocket = forest.pockets[id];
  pocket.merged_volume_mm3 = pocket.volume_mm3;
  pocket.subtree_gap_mm = pocket.birth_gap_mm;
  pocket.kept = true;
  for (int c : pocket.children) {
    merge_subtree(forest, c, threshold_mm3, min_gap_mm);
    forest.pockets[id].subtree_gap_mm =
        std::max(forest.pockets[id].subtree_gap_mm, forest.pockets[c].subtree_gap_mm);
  }
  int biggest = -1;
  for (int c : forest.pockets[id].children) {
    AirPocket& child = forest.pockets[c];
    const bool child_is_leaf = std::none_of(child.children.begin(), child.children.end(),
                                            [&](int g) { return forest.pockets[g].kept; });
    if (child_is_leaf && below_bounds(child, threshold_mm3, min_gap_mm)) {
      child.kept = false;
      forest.pockets[id].merged_volume_mm3 += child.merged_volume_mm3;
    }
    if (biggest < 0 || child.merged_volume_mm3 > forest.pockets[biggest].merged_volume_mm3) {
      biggest = c;
    }
  }
  AirPocket& self = forest.pockets[id];
  // A pocket whose branches were all trimmed is vented where its largest branch closed.
  self.vent_vertex = biggest < 0 ? self.last_vertex : forest.pockets[biggest].vent_vertex;
  self.vent_point_mm = biggest < 0 ? self.closing_point_mm : forest.pockets[biggest].vent_point_mm;
}

void drop_subtree(AirPocketForest& forest, int id)
{
  AirPocket& pocket = forest.pockets[id];
  pocket.kept = false;
  pocket.dropped = true;
  for (int c : pocket.children) {
    drop_subtree(forest, c);
  }
}

}  // namespace

void measure_pocket_gaps(AirPocketForest& forest, const CollisionTarget& target)
{
  for (AirPocket& pocket : forest.pockets) {
    double gap = 0.0;
    for (Eigen::Index i = 0; i < pocket.birth_positions_mm.rows(); ++i) {
      gap = std::max(gap, target.nearest(pocket.birth_positions_mm.row(i).transpose()).signed_distance_mm);
    }
    pocket.birth_gap_mm = gap;
  }
}

double sliver_gap_mm(double thickness_mm)
{
  return 1.5 * thickness_mm;
}

void merge_small_pockets(AirPocketForest& forest, double threshold_mm3, double min_gap_mm)
{
  if (!(threshold_mm3 >= 0.0)) {
    throw InputError(fmt::format("--vent-threshold-mm3: must be >= 0, got {}", threshold_mm3));
  }
  if (!(min_gap_mm >= 0.0)) {
    throw InputError(fmt::format("pocket gap bound: must be >= 0 mm, got {}", min_gap_mm));
  }
  for (AirPocket& pocket : forest.pockets) {
    pocket.kept = false;
    pocket.dropped = false;
  }
  for (const AirPocket& pocket : forest.pockets) {
    if (pocket.parent >= 0) {
      continue;
    }
    merge_subtree(forest, pocket.id, threshold_mm3, min_gap_mm);
    const AirPocket& root = forest.pockets[pocket.id];
    const bool kept_child = std::any_of(root.children.begin(), root.children.end(),
                                        [&](int c) { return forest.pockets[c].kept; });
    if (!kept_child && below_bounds(root, threshold_mm3, min_gap_mm)) {
      drop_subtree(forest, pocket.id);
    }
  }
}

void write_air_pockets_json(const std::string& path, const AirPocketForest& forest, double threshold_mm3)
{
  nlohmann::json nodes = nlohmann::json::array();
  for (const AirPocket& p : forest.pockets) {
    std::string state = p.dropped ? "dropped" : (p.kept ? "kept" : "merged");
    nodes.push_back(
        {{"id", p.id},
         {"parent", p.parent < 0 ? nlohmann::json(nullptr) : nlohmann::json(p.parent)},
         {"children", p.children},
         {"birth_step", p.birth_step},
         {"death_step", p.death_step < 0 ? nlohmann::json(nullptr) : nlohmann::json(p.death_step)},
         {"kind", p.children.empty() ? (p.closed ? "leaf" : "open") : "split"},
         {"volume_mm3", p.volume_mm3},
         {"merged_volume_mm3", p.merged_volume_mm3},
         {"birth_gap_mm", p.birth_gap_mm},
         {"subtree_gap_mm", p.subtree_gap_mm},
         {"state", state},
         {"plate_vented", p.plate_vented},
         {"triangles", p.triangles.size()},
         {"last_vertex", p.last_vertex}});
  }
  const nlohmann::json doc = {{"threshold_mm3", threshold_mm3},
                              {"raw_count", forest.raw_count()},
                              {"kept_count", forest.kept_count()},
                              {"vent_leaves", forest.vent_leaves()},
                              {"pockets", nodes}};
  detail::write_text_file(path, doc.dump(2) + "\n");
}

}  // namespace thermoform::sim
