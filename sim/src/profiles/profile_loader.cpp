// Machine and material profiles: strict JSON (schema version, no unknown keys, every field
// present and in range) so that a typo never silently falls back to a default.

#include "thermoform/sim/profile_loader.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <system_error>

#include "thermoform/sim/errors.hpp"

#ifndef THERMOFORM_SOURCE_CONFIG_DIR
#define THERMOFORM_SOURCE_CONFIG_DIR ""
#endif
#ifndef THERMOFORM_INSTALL_CONFIG_DIR
#define THERMOFORM_INSTALL_CONFIG_DIR "/usr/local/share/thermoform/config"
#endif

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

/// A number field: its JSON key (the struct member's name), where it goes and what it must satisfy.
template <typename Profile>
struct NumberField {
  const char* key;
  double Profile::*member;
  std::function<const char*(double, const Profile&)> check;  // nullptr-returning when fine
};

const char* positive(double v)
{
  return v > 0.0 ? nullptr : "must be > 0";
}
const char* non_negative(double v)
{
  return v >= 0.0 ? nullptr : "must be >= 0";
}

template <typename Profile>
std::function<const char*(double, const Profile&)> just(const char* (*check)(double))
{
  return [check](double v, const Profile&) { return check(v); };
}

const std::vector<NumberField<MaterialProfile>>& material_fields()
{
  using M = MaterialProfile;
  static const std::vector<NumberField<M>> fields = {
      {"youngs_modulus_pa", &M::youngs_modulus_pa, just<M>(positive)},
      {"poisson_ratio", &M::poisson_ratio,
       [](double v, const M&) { return v > 0.0 && v <= 0.5 ? nullptr : "must be in (0, 0.5]"; }},
      {"yield_stress_pa", &M::yield_stress_pa, just<M>(positive)},
      {"hardening_pa", &M::hardening_pa, just<M>(non_negative)},
      {"thickness_mm", &M::thickness_mm, just<M>(positive)},
      {"repulsion_n_per_m3", &M::repulsion_n_per_m3, just<M>(positive)},
      {"friction", &M::friction, just<M>(non_negative)},
      {"heat_seconds", &M::heat_seconds, just<M>(positive)},
      {"transfer_limit_seconds", &M::transfer_limit_seconds, just<M>(positive)},
      {"vacuum_hold_seconds", &M::vacuum_hold_seconds, just<M>(positive)},
  };
  return fields;
}

const std::vector<NumberField<MachineProfile>>& machine_fields()
{
  using M = MachineProfile;
  // Fields are checked in this order, so a check may rely on fields listed before it.
  static const std::vector<NumberField<M>> fields = {
      {"working_area_x_mm", &M::working_area_x_mm, just<M>(positive)},
      {"working_area_y_mm", &M::working_area_y_mm, just<M>(positive)},
      {"sheet_x_mm", &M::sheet_x_mm,
       [](double v, const M& m) {
         return v >= m.working_area_x_mm ? nullptr : "must be >= working_area_x_mm";
       }},
      {"sheet_y_mm", &M::sheet_y_mm,
       [](double v, const M& m) {
         return v >= m.working_area_y_mm ? nullptr : "must be >= working_area_y_mm";
       }},
      {"sheet_start_height_mm", &M::sheet_start_height_mm, just<M>(positive)},
      {"max_draw_depth_mm", &M::max_draw_depth_mm,
       [](double v, const M& m) {
         return v > 0.0 && v <= m.sheet_start_height_mm ? nullptr
                                                        : "must be > 0 and <= sheet_start_height_mm";
       }},
      {"max_pressure_pa", &M::max_pressure_pa, just<M>(positive)},
      {"plate_hole_pitch_mm", &M::plate_hole_pitch_mm, just<M>(positive)},
      {"plate_hole_diameter_mm", &M::plate_hole_diameter_mm,
       [](double v, const M& m) {
         return v > 0.0 && v < m.plate_hole_pitch_mm ? nullptr : "must be > 0 and < plate_hole_pitch_mm";
       }},
      {"vent_opening_mm", &M::vent_opening_mm, just<M>(positive)},
      {"vent_channel_mm", &M::vent_channel_mm,
       [](double v, const M& m) { return v >= m.vent_opening_mm ? nullptr : "must be >= vent_opening_mm"; }},
      {"vent_channel_depth_mm", &M::vent_channel_depth_mm, just<M>(positive)},
      {"vent_flow_cm3_per_s", &M::vent_flow_cm3_per_s, just<M>(positive)},
  };
  return fields;
}

json parse_json(const std::string& text, const std::string& source)
{
  try {
    return json::parse(text);
  } catch (const json::exception& error) {  // parse_error, and out_of_range for overflowing numbers
    std::string what = error.what();
    // nlohmann's messages start with "[json.exception.parse_error.101] "; keep the useful part.
    if (const auto bracket = what.find("] "); bracket != std::string::npos) {
      what = what.substr(bracket + 2);
    }
    throw InputError(fmt::format("{}: not valid JSON: {}", source, what));
  }
}

/// The common part: object, schema, name, no unknown keys, every number field.
template <typename Profile>
Profile parse_profile(const std::string& text, const std::string& source,
                      const std::vector<NumberField<Profile>>& fields,
                      const std::set<std::string>& other_keys,
                      const std::function<void(const json&, Profile&)>& parse_others)
{
  const json document = parse_json(text, source);
  if (!document.is_object()) {
    throw InputError(fmt::format("{}: the profile must be a JSON object", source));
  }
  std::set<std::string> known = {"schema", "name"};
  known.insert(other_keys.begin(), other_keys.end());
  for (const auto& field : fields) {
    known.insert(field.key);
  }
  for (const auto& [key, value] : document.items()) {
    if (known.count(key) == 0) {
      throw InputError(fmt::format("{}: {}: unknown key", source, key));
    }
  }
  if (!document.contains("schema")) {
    throw InputError(
        fmt::format("{}: schema: missing (this build reads schema {})", source, profile_schema_version));
  }
  if (!document["schema"].is_number_integer() || document["schema"].get<long>() != profile_schema_version) {
    throw InputError(fmt::format("{}: schema: {} is not supported (this build reads schema {})", source,
                                 document["schema"].dump(), profile_schema_version));
  }
  Profile profile;
  profile.name = fs::path(source).stem().string();
  if (document.contains("name")) {
    if (!document["name"].is_string() || document["name"].get<std::string>().empty()) {
      throw InputError(fmt::format("{}: name: must be a non-empty string", source));
    }
    profile.name = document["name"].get<std::string>();
  }
  for (const auto& field : fields) {
    if (!document.contains(field.key)) {
      throw InputError(fmt::format("{}: {}: missing", source, field.key));
    }
    const json& value = document[field.key];
    if (!value.is_number()) {
      throw InputError(fmt::format("{}: {}: must be a number, got {}", source, field.key, value.dump()));
    }
    const double number = value.get<double>();
    if (!std::isfinite(number)) {
      throw InputError(fmt::format("{}: {}: must be a finite number", source, field.key));
    }
    profile.*field.member = number;
  }
  for (const auto& field : fields) {
    if (const char* problem = field.check(profile.*field.member, profile)) {
      throw InputError(fmt::format("{}: {}: {}, got {}", source, field.key, problem, profile.*field.member));
    }
  }
  parse_others(document, profile);
  // The canonical dump: keys sorted (nlohmann's object is a std::map), no whitespace.
  profile.content_hash = fnv1a64_hex(document.dump());
  return profile;
}

std::string read_text(const fs::path& file)
{
  std::error_code ec;
  if (!fs::exists(file, ec)) {
    throw InputError(fmt::format("{}: no such file", file.string()));
  }
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in) {
    throw InputError(fmt::format("{}: cannot read the file", file.string()));
  }
  return text.str();
}

fs::path resolve(const std::string& name_or_path, const fs::path& config_dir, const char* folder)
{
  const bool is_path = name_or_path.find('/') != std::string::npos ||
                       (name_or_path.size() >= 5 && name_or_path.substr(name_or_path.size() - 5) == ".json");
  if (is_path) {
    return fs::path(name_or_path);
  }
  if (name_or_path.empty()) {
    throw InputError(fmt::format("{} profile: empty name", folder));
  }
  return config_dir / folder / (name_or_path + ".json");
}

}  // namespace

std::string fnv1a64_hex(const std::string& text)
{
  std::uint64_t hash = 14695981039346656037ull;
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return fmt::format("{:016x}", hash);
}

MaterialProfile parse_material_profile(const std::string& json_text, const std::string& source_name)
{
  return parse_profile<MaterialProfile>(
      json_text, source_name, material_fields(), {"surface", "calibrated_from"},
      [&](const json& document, MaterialProfile& profile) {
        // Written by `thermoform-sim calibrate`: where the fitted values came from.
        if (document.contains("calibrated_from")) {
          const json& from = document["calibrated_from"];
          if (!from.is_object() || !from.contains("measurement_hash") ||
              !from["measurement_hash"].is_string()) {
            throw InputError(
                fmt::format("{}: calibrated_from: expected an object with measurement_hash", source_name));
          }
          profile.calibrated_from_measurement_hash = from["measurement_hash"].get<std::string>();
        }
        if (!document.contains("surface")) {
          throw InputError(fmt::format("{}: surface: missing (smooth or rough)", source_name));
        }
        const json& surface = document["surface"];
        const auto named = surface.is_string() ? base::from_name<MoldSurface>(surface.get<std::string>())
                                               : std::nullopt;
        if (named) {
          profile.surface = *named;
        } else {
          throw InputError(fmt::format("{}: surface: must be \"smooth\" or \"rough\", got {}", source_name,
                                       surface.dump()));
        }
      });
}

MachineProfile parse_machine_profile(const std::string& json_text, const std::string& source_name)
{
  return parse_profile<MachineProfile>(json_text, source_name, machine_fields(), {},
                                       [](const json&, MachineProfile&) {});
}

MaterialProfile load_material_profile(const fs::path& file)
{
  return parse_material_profile(read_text(file), file.string());
}

MachineProfile load_machine_profile(const fs::path& file)
{
  return parse_machine_profile(read_text(file), file.string());
}

MaterialProfile resolve_material(const std::string& name_or_path, const fs::path& config_dir)
{
  return load_material_profile(resolve(name_or_path, config_dir, "materials"));
}

MachineProfile resolve_machine(const std::string& name_or_path, const fs::path& config_dir)
{
  return load_machine_profile(resolve(name_or_path, config_dir, "machines"));
}

fs::path default_config_dir()
{
  if (const char* from_environment = std::getenv("THERMOFORM_CONFIG_DIR");
      from_environment != nullptr && *from_environment != '\0') {
    return fs::path(from_environment);
  }
  std::error_code ec;
  const fs::path source_tree(THERMOFORM_SOURCE_CONFIG_DIR);
  if (!source_tree.empty() && fs::is_directory(source_tree, ec)) {
    return source_tree;
  }
  return fs::path(THERMOFORM_INSTALL_CONFIG_DIR);
}

}  // namespace thermoform::sim
