#pragma once
// The fabrication kit's geometry (Sec. 6.2, docs/kit.md): the model's footprint, the plate's hole grid,
// where each vent drains, where the pins go, and the three parts as solids in the machine frame:
//   plate   z in [-spacer - plate, -spacer]   (its bottom on the container's floor)
//   spacer  z in [-spacer, 0]                 (pins down into the plate, up into the model)
//   model   z >= 0, exactly where the simulation had it (Mold::vertices_mm)

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/kit.hpp"
#include "thermoform/sim/profiles.hpp"

#include "kit/kit_solids.hpp"
#include "pockets/vents.hpp"

namespace thermoform::sim {

/// The model's outline where it meets the bed, holes included, as a triangulated region.
struct Footprint {
  PlanarRegion region;
  double area_mm2 = 0.0;
  double diameter_mm = 0.0;  ///< largest distance between two outline points
  /// false: the model has no flat face on the bed (less than 1 mm^2 within 0.01 mm of its lowest
  /// point); the region is then the convex outline of the lowest 1 mm, and `note` says so.
  bool flat = true;
  std::string note;
};

/// The footprint of a closed mold in the machine frame. The faces on the bed (all corners within
/// 0.01 mm of the lowest z, facing down) are the region itself, so the spacer's outline is the model's.
[[nodiscard]] Footprint model_footprint(const Mold& mold, const std::string& name);

/// Whether p lies in the region, and its distance to the region's boundary.
[[nodiscard]] bool region_contains(const PlanarRegion& region, const Eigen::Vector2d& p);
[[nodiscard]] double distance_to_boundary(const PlanarRegion& region, const Eigen::Vector2d& p);

/// The plate's hole centres: (i * pitch, j * pitch) for |i| <= working_area_x / 2 / pitch (the grid the
/// air pockets were vented through, mark_plate_vented), with their indices.
struct PlateHole {
  int i = 0;
  int j = 0;
  Eigen::Vector2d centre_mm = Eigen::Vector2d::Zero();
};
[[nodiscard]] std::vector<PlateHole> plate_holes(const MachineProfile& machine);

/// The fixing plate as assembled (top at z = -spacer height). Throws InputError when the container
/// cannot hold the hole grid.
[[nodiscard]] Solid make_kit_plate(const MachineProfile& machine);

/// The air's way from a vent's opening on the model's surface to the plate's underside, as a polyline
/// along the channels' axes (machine frame); empty when the vent drains beside the spacer.
struct VentPath {
  int pocket_id = -1;
  std::vector<Eigen::Vector3d> points;
};

struct Kit {
  Solid plate;
  Solid spacer;
  Mold model;  ///< the (vented) model with its pin holes, machine frame, the input's placement
  Footprint footprint;
  std::vector<VentPath> vent_paths;
  KitSummary summary;
  std::vector<std::string> warnings;
};

/// Builds the kit around `model` (closed, machine frame, as loaded: it gives the footprint) and `vented`
/// (the same model with its vent channels cut, or `model` itself: it gets the pin holes), whose `vents`
/// drain through the spacer. `name` names the model in errors. Throws InputError with one line
/// when there is no kit for it: a model whose lowest point is not on the bed (z = 0), a footprint larger
/// than the plate, too small for two pins (fewer than two usable hole centres under solid model), a
/// model that is not a closed surface without self-intersections.
[[nodiscard]] Kit build_kit(const Mold& model, const Mold& vented, const std::vector<Vent>& vents,
                            const MachineProfile& machine, const std::string& name);

/// DIR/kit/plate.stl, spacer.stl, kit.3mf and assembly.png (all machine mm). Throws InputError naming a
/// file that cannot be written.
void write_kit_files(const std::filesystem::path& kit_dir, const Kit& kit, const MachineProfile& machine,
                     const std::string& title);

/// Writes the three parts placed as assembled into one 3MF (lib3mf), one object each, in mm.
void write_kit_3mf(const std::filesystem::path& path, const Kit& kit);

/// The meshes of a 3MF written by write_kit_3mf, by object name, with their build transforms applied
/// (for tests; the assembly's shift is the plate's lowest corner). Throws InputError when unreadable.
[[nodiscard]] std::vector<std::pair<std::string, Solid>> read_kit_3mf(const std::filesystem::path& path);

/// An exploded side view of plate, spacer and model with the pins and the vent paths, a title, a
/// legend and a scale in mm.
void write_assembly_png(const std::filesystem::path& path, const Kit& kit, const MachineProfile& machine,
                        const std::string& title);

/// Mold <-> Solid (the mold's placement and name kept by the caller).
[[nodiscard]] Solid solid_of(const Mold& mold);

}  // namespace thermoform::sim
