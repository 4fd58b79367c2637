#pragma once
// Generated molds: closed, genus 0, in mm and already placed (centred, lowest point on the bed),
// for tests, the benchmark and the calibration. Each throws InputError like place_mold() when the shape
// does not fit `machine`, and std::invalid_argument for non-positive sizes.

#include <vector>

#include "thermoform/sim/errors.hpp"
#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"

#include "mesh/mold_loader.hpp"

namespace thermoform::sim {

/// The paper's truncated cone (Sec. 7.1) by default: height 30 mm, top radius 10 mm, bottom radius 20 mm,
/// `segments` around (top and bottom caps are fans around a centre vertex).
[[nodiscard]] Mold make_truncated_cone(double height_mm = 30.0, double top_radius_mm = 10.0,
                                       double bottom_radius_mm = 20.0, int segments = 128,
                                       const MachineProfile& machine = {});

/// A spherical-cap dent into the top face of a block: centre (x, y) relative to the block's centre,
/// radius of the dent's rim and depth at its centre, in mm.
struct Dent {
  double x_mm = 0.0;
  double y_mm = 0.0;
  double radius_mm = 5.0;
  double depth_mm = 1.0;
};

/// A box size_x x size_y x height with `dents` pressed into its top face. Depths add where dents overlap,
/// so a small dent inside a wide one is cut into the wide dent's floor (nested pockets). The top face is a
/// regular grid with edges of at most `top_edge_mm` (and at most a sixth of the smallest dent radius).
[[nodiscard]] Mold make_block_with_dents(double size_x_mm, double size_y_mm, double height_mm,
                                         std::vector<Dent> dents, const MachineProfile& machine = {},
                                         double top_edge_mm = 0.5);

/// A box whose top carries a square grid of spherical-cap bumps (pitch, rim radius, height in mm). A sheet
/// resting on the bump tops traps, per grid cell, pitch^2 * bump_height minus one bump's volume of air;
/// the defaults give about 0.49 mm^3 per cell (see bump_field_cell_air_mm3()).
[[nodiscard]] Mold make_bump_field(double size_x_mm = 20.0, double size_y_mm = 20.0, double height_mm = 10.0,
                                   double bump_pitch_mm = 1.5, double bump_radius_mm = 0.6,
                                   double bump_height_mm = 0.3, const MachineProfile& machine = {});

/// Air volume per grid cell of make_bump_field() between the bump tops' plane and the top face, mm^3.
[[nodiscard]] double bump_field_cell_air_mm3(double bump_pitch_mm, double bump_radius_mm,
                                             double bump_height_mm);

}  // namespace thermoform::sim
