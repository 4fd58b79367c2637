#pragma once
// Reading machine and material profiles (JSON, "schema": 1) with strict validation.

#include <filesystem>
#include <string>

#include "thermoform/sim/profiles.hpp"

namespace thermoform::sim {

/// The profile schema version this build reads.
inline constexpr int profile_schema_version = 1;

/// Reads a material profile: every MaterialProfile field by its member name (content_hash excluded), plus
/// "schema": 1 and an optional "name" (default: the file's stem). Unknown or missing keys, wrong types and
/// invalid values (negative, NaN, nu outside (0, 0.5], heat_seconds <= 0, ...) throw InputError
/// "<file>: <field>: <problem>". content_hash is the FNV-1a 64 hex hash of the canonical JSON dump.
[[nodiscard]] MaterialProfile load_material_profile(const std::filesystem::path& file);

/// Reads a machine profile, as load_material_profile() with MachineProfile's members.
[[nodiscard]] MachineProfile load_machine_profile(const std::filesystem::path& file);

/// Parses a material profile from JSON text; `source_name` names it in errors and is the default name.
[[nodiscard]] MaterialProfile parse_material_profile(const std::string& json_text,
                                                     const std::string& source_name);
/// Parses a machine profile from JSON text, as parse_material_profile().
[[nodiscard]] MachineProfile parse_machine_profile(const std::string& json_text,
                                                   const std::string& source_name);

/// A name or a path: "pe-1mm" -> <config_dir>/materials/pe-1mm.json; a value containing '/' or ending in
/// .json is a path. Throws InputError as load_material_profile() (a missing file names the path tried).
[[nodiscard]] MaterialProfile resolve_material(const std::string& name_or_path,
                                               const std::filesystem::path& config_dir);
/// As resolve_material(), in <config_dir>/machines/.
[[nodiscard]] MachineProfile resolve_machine(const std::string& name_or_path,
                                             const std::filesystem::path& config_dir);

/// The config directory: $THERMOFORM_CONFIG_DIR if set, else the source tree's config/ if it exists,
/// else <prefix>/share/thermoform/config.
[[nodiscard]] std::filesystem::path default_config_dir();

/// FNV-1a 64-bit hash of `text` as 16 lowercase hex digits (the profiles' content_hash).
[[nodiscard]] std::string fnv1a64_hex(const std::string& text);

}  // namespace thermoform::sim
