#pragma once
// The fabrication kit (Sec. 6.2, docs/kit.md): a fixing plate that fits the machine's mold container,
// a spacer per model (its footprint extruded, with pins down into the plate and up into the model and
// the vents continued to plate holes) and the model's pin holes. All lengths in mm, machine frame.

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "thermoform/sim/profiles.hpp"

namespace thermoform::sim {

/// One pin of the spacer: down into plate hole (hole_i, hole_j) and, at the same x-y, up into the model.
struct KitPin {
  int hole_i = 0;  ///< plate hole at (hole_i * pitch, hole_j * pitch)
  int hole_j = 0;
  Eigen::Vector3d machine_mm = Eigen::Vector3d::Zero();  ///< the pin's axis at the spacer's top (z = 0)
  Eigen::Vector3d model = Eigen::Vector3d::Zero();       ///< the same point in the model's own coordinates
};

/// Where one vent drains: from its exit in the model's bottom through the spacer into a plate hole.
struct KitVentDrain {
  int pocket_id = -1;
  Eigen::Vector2d exit_mm = Eigen::Vector2d::Zero();  ///< the vent's vertical channel, machine x-y
  /// "over_hole": the channel ends over a plate hole; "groove": a groove in the spacer's bottom leads
  /// to the hole; "beside_spacer": the exit is outside the footprint and drains into the container.
  std::string route;
  int hole_i = 0;
  int hole_j = 0;
  double groove_length_mm = 0.0;
};

/// summary.json's "kit" section.
struct KitSummary {
  bool written = false;
  std::string reason;  ///< why not, when !written
  double spacer_height_mm = 0.0;
  double plate_thickness_mm = 0.0;
  double plate_x_mm = 0.0;
  double plate_y_mm = 0.0;
  double pin_diameter_mm = 0.0;
  double pin_length_mm = 0.0;
  double plate_hole_diameter_mm = 0.0;
  double model_hole_diameter_mm = 0.0;
  double model_hole_depth_mm = 0.0;
  double fit_clearance_mm = 0.0;
  double footprint_area_mm2 = 0.0;
  double footprint_diameter_mm = 0.0;
  bool footprint_flat = true;  ///< false: extruded from the model's lowest outline (a note says so)
  double pin_distance_mm = 0.0;
  std::vector<KitPin> pins;
  std::vector<KitVentDrain> drains;
  std::vector<std::string> files;  ///< relative to the plan's output directory
};

/// The plate's outer size: the container's inner size minus the fit clearance.
[[nodiscard]] Eigen::Vector2d kit_plate_size_mm(const MachineProfile& machine);

/// The pins' diameter: plate_hole_diameter_mm - kit.fit_clearance_mm.
[[nodiscard]] double kit_pin_diameter_mm(const MachineProfile& machine);

/// Writes the fixing plate (the same for every model) as a binary STL in machine mm, the plate's top at
/// z = -kit.spacer_height_mm as assembled. Throws InputError naming `path` when it cannot be written.
void write_kit_plate_stl(const MachineProfile& machine, const std::filesystem::path& path);

}  // namespace thermoform::sim
