#pragma once
// Machine and material profiles (config/machines/*.json, config/materials/*.json).

#include <array>
#include <string>

#include "thermoform/base/enum_names.hpp"

namespace thermoform::sim {

enum class MoldSurface { smooth, rough };
constexpr std::array<base::EnumName<MoldSurface>, 2> enum_names(MoldSurface)
{
  return {{{MoldSurface::smooth, "smooth"}, {MoldSurface::rough, "rough"}}};
}

/// The sheet material and the heat recipe its parameters were calibrated for (SI units).
struct MaterialProfile {
  std::string name;
  double youngs_modulus_pa = 1.0e6;              ///< Y
  double poisson_ratio = 0.5;                    ///< nu, in (0, 0.5]
  double yield_stress_pa = 220.0;                ///< sigma0
  double hardening_pa = 1000.0;                  ///< K
  double thickness_mm = 1.0;                     ///< h0
  double repulsion_n_per_m3 = 5.0e8;             ///< k_r
  double friction = 0.8;                         ///< mu
  MoldSurface surface = MoldSurface::smooth;     ///< rough: a vertex sticks as soon as it touches
  double heat_seconds = 300.0;                   ///< the recipe: heater on-time
  double transfer_limit_seconds = 20.0;          ///< heater off -> clip down on the container
  double vacuum_hold_seconds = 30.0;             ///< pump on-time after forming
  std::string content_hash;                      ///< hash of the profile file's canonical content
  std::string calibrated_from_measurement_hash;  ///< set in profiles written by `thermoform-sim calibrate`
};

/// The fabrication kit of Sec. 6.2 (docs/kit.md): the fixing plate that fits the mold container, the
/// spacer under the model and the pins that register them. Defaults are the paper's former. The pin
/// diameter is not a field: it is plate_hole_diameter_mm - fit_clearance_mm, so the plate's holes fit the
/// pins by construction.
struct KitProfile {
  double container_x_mm = 120.0;  ///< inner size of the mold container the plate fits into
  double container_y_mm = 120.0;
  double plate_thickness_mm = 4.0;  ///< the fixing plate; its holes are the plate_hole_* grid
  double pin_length_mm = 3.0;       ///< pins down into the plate and up into the model
  double fit_clearance_mm = 0.2;    ///< the printer's fit: hole diameter minus pin (or plate) size
  double spacer_height_mm = 5.0;    ///< the spacer's extrusion under the model
};

/// The geometric formability rules of a machine (docs/formability.md), the profile's optional
/// "formability" object. Absent: these defaults, so older profiles read unchanged and keep their hash.
struct FormabilityRules {
  double min_draft_deg = 3.0;    ///< walls steeper than 90 - this (draft below it) are marked
  double clamp_margin_mm = 5.0;  ///< free sheet wanted between the part's footprint and the clamp frame
  /// Formed sheet thinner than this fraction of h0 is a tearing risk (a simulation finding). Optional
  /// in the profile's object.
  double min_thickness_fraction = 0.35;
};

/// One vacuum former (SI units where not in mm).
struct MachineProfile {
  std::string name;
  double working_area_x_mm = 110.0;  ///< the clamped sheet boundary
  double working_area_y_mm = 110.0;
  double sheet_x_mm = 130.0;
  double sheet_y_mm = 130.0;
  double sheet_start_height_mm = 60.0;  ///< clip height above the bed before loading
  double max_draw_depth_mm = 50.0;      ///< tallest model the machine can form
  double max_pressure_pa = 80000.0;     ///< largest pressure difference the pump reaches
  double plate_hole_pitch_mm = 10.0;    ///< fixing-plate hole grid (Sec. 6.2)
  double plate_hole_diameter_mm = 2.0;
  double vent_opening_mm = 1.0;        ///< vent hole: narrow channel diameter
  double vent_channel_mm = 3.0;        ///< wide channel diameter
  double vent_channel_depth_mm = 3.0;  ///< wide channel starts this far below the surface
  double vent_flow_cm3_per_s = 100.0;  ///< flow capacity per hole
  KitProfile kit;                      ///< the profile's optional "kit" object
  FormabilityRules formability;        ///< the profile's optional "formability" object
  std::string content_hash;
};

}  // namespace thermoform::sim
