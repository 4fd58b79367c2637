#pragma once
// Reading a model file and turning it into a Mold: validated, closed, scaled and
// placed on the bed of one machine. OpenMesh and file formats stay behind this header.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/plan_options.hpp"
#include "thermoform/sim/profiles.hpp"

namespace thermoform::sim {

/// How to interpret a model's coordinates (the CLI's --units, --fit-mm, --up). Unset units and up take
/// the format's own convention: mm and +Z for STL, OBJ, PLY, OFF and 3MF (its unit attribute), metres and
/// +Y for glTF (docs/sim-inputs.md).
struct MoldLoadOptions {
  std::optional<std::string> units;  ///< unit of the file's coordinates: mm, cm, m or in
  std::optional<double> fit_mm;  ///< if set: uniform scale so the larger horizontal extent is this many mm
  std::optional<char> up;        ///< the model's up axis: 'z' or 'y' (y up is rotated to z up)
  /// false: a footprint larger than the working area or a height beyond the draw depth is not an error
  /// (`thermoform-sim check` reports them as findings instead).
  bool check_machine_fit = true;
};

/// The load options a plan's (or a check's) options ask for: --units, --fit-mm, --up. `options` must be
/// validated (validate_plan_options: up is "z" or "y").
[[nodiscard]] MoldLoadOptions mold_load_options(const PlanOptions& options);

/// Millimetres per unit for "mm", "cm", "m", "in"; throws InputError naming `units` otherwise.
[[nodiscard]] double millimetres_per_unit(const std::string& units);

/// Reads a model and makes it a mold for `machine`.
/// Formats by extension (case-insensitive): .stl (ascii and binary), .obj (+ .mtl: map_Kd, also Windows
/// paths like .\tex.jpg, resolved relative to the .mtl; per-corner UVs), .ply (UVs if present), .off,
/// .gltf/.glb (metres, +Y up; base-colour texture and its UVs) and .3mf (its unit, +Z up; texture2dgroup),
/// each format's units and up applying unless `options` says otherwise (docs/sim-inputs.md).
/// Then as place_mold(). An open mesh whose boundary is one loop is closed by extruding that loop straight
/// down to the bed (Mold::notes says so, Mold::closing_faces_begin marks the added faces).
/// Throws InputError with one line "<file>: <problem>" for: missing/unreadable file, unknown format,
/// no triangles, NaN/inf coordinates, non-manifold edges (count and first vertex), an open mesh with several
/// boundary loops, several separate parts, genus > 0, a footprint larger than the working area, a model
/// taller than max_draw_depth_mm, a bad --units/--fit-mm/--up value; for glTF and 3MF also a bad accessor,
/// a missing texture image, a non-triangle primitive (docs/sim-inputs.md lists the messages).
[[nodiscard]] Mold load_mold(const std::filesystem::path& path, const MoldLoadOptions& options,
                             const MachineProfile& machine);

/// The texture files of the materials a model's faces use (OBJ: map_Kd of each `usemtl` material, resolved
/// as load_mold() does; glTF: an image file beside the .gltf; files not found and images stored inside the
/// model file are left out), in order of first use; empty for formats without materials.
/// Reads the file but does not validate the mesh; throws InputError when it cannot be read.
[[nodiscard]] std::vector<std::string> model_texture_paths(const std::filesystem::path& path);

/// The same checks, closing and placement for a mesh made in memory (generated molds, tests).
/// `vertices` are in the model's units and frame; `source_name` names it in errors and in Mold::source_path.
/// Throws InputError as load_mold().
[[nodiscard]] Mold place_mold(Positions3 vertices, Triangles faces, const MoldLoadOptions& options,
                              const MachineProfile& machine, std::string source_name);

/// Writes the mold as a binary STL, atomically (temporary file, then rename). With `to_model_coordinates`
/// the vertices go back to the model's own frame and units (Placement::to_model), else machine mm.
/// Throws InputError naming `path` when it cannot be written.
void write_stl(const Mold& mold, const std::filesystem::path& path, bool to_model_coordinates);

}  // namespace thermoform::sim
