// Machine and material profiles: strict JSON (schema version, no unknown keys, every field
// present and in range) so that a typo never silently falls back to a default.

#include "thermoform/sim/profile_loader.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <system_error>
#include <tuple>
#include <utility>
#include <vector>

#include "thermoform/base/strict_json.hpp"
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

/// The optional "kit" object (Sec. 6.2, docs/kit.md). Absent: the paper's former (KitProfile's
/// defaults), so profiles written before the kit existed read unchanged and keep their hash. Present:
/// every key is required, as in the rest of the profile.
void parse_machine_kit(base::ObjectReader& r, MachineProfile& machine)
{
  auto reader = r.optional_object("kit");
  if (!reader) {
    return;
  }
  KitProfile& kit = machine.kit;
  const std::pair<const char*, double KitProfile::*> keys[] = {
      {"container_x_mm", &KitProfile::container_x_mm},
      {"container_y_mm", &KitProfile::container_y_mm},
      {"plate_thickness_mm", &KitProfile::plate_thickness_mm},
      {"pin_length_mm", &KitProfile::pin_length_mm},
      {"fit_clearance_mm", &KitProfile::fit_clearance_mm},
      {"spacer_height_mm", &KitProfile::spacer_height_mm}};
  for (const auto& [key, member] : keys) {
    kit.*member = reader->number(key);
  }
  // The plate must carry the whole hole grid the pockets were vented through (air_pockets.cpp: holes
  // at i * pitch for |i| <= working area / 2 / pitch) with 1 mm of wall beyond the outermost holes.
  auto grid_span = [&](double working_area_mm) {
    const double holes = std::floor(working_area_mm / 2.0 / machine.plate_hole_pitch_mm);
    return 2.0 * holes * machine.plate_hole_pitch_mm + machine.plate_hole_diameter_mm + 2.0;
  };
  const double clearance = kit.fit_clearance_mm;
  if (!(clearance > 0.0 && clearance < machine.plate_hole_diameter_mm / 2.0)) {
    reader->fail("fit_clearance_mm",
                 fmt::format("must be > 0 and < plate_hole_diameter_mm / 2, got {}", clearance));
  }
  for (const auto& [key, size, area] :
       {std::tuple{"container_x_mm", kit.container_x_mm, machine.working_area_x_mm},
        std::tuple{"container_y_mm", kit.container_y_mm, machine.working_area_y_mm}}) {
    const double needed = grid_span(area) + clearance;
    if (!(size >= needed)) {
      reader->fail(key, fmt::format("must hold the plate's hole grid and the clearance (>= {:g}), got {}",
                                    needed, size));
    }
  }
  if (!(kit.plate_thickness_mm > 0.0)) {
    reader->fail("plate_thickness_mm", fmt::format("must be > 0, got {}", kit.plate_thickness_mm));
  }
  if (!(kit.pin_length_mm > 0.0 && kit.pin_length_mm <= kit.plate_thickness_mm)) {
    reader->fail("pin_length_mm",
                 fmt::format("must be > 0 and <= plate_thickness_mm, got {}", kit.pin_length_mm));
  }
  // The spacer carries the vent grooves (vent_channel_mm deep) in its bottom with 1 mm above them.
  if (!(kit.spacer_height_mm >= machine.vent_channel_mm + 1.0)) {
    reader->fail("spacer_height_mm",
                 fmt::format("must be >= vent_channel_mm + 1, got {}", kit.spacer_height_mm));
  }
  reader->finish();
}

/// The optional "formability" object (docs/formability.md). Absent: FormabilityRules' defaults, so older
/// profiles read unchanged and keep their hash. Present: the geometric rules' keys are required,
/// min_thickness_fraction (the simulation's rule) is optional.
void parse_machine_formability(base::ObjectReader& r, MachineProfile& machine)
{
  auto reader = r.optional_object("formability");
  if (!reader) {
    return;
  }
  FormabilityRules& rules = machine.formability;
  rules.min_draft_deg = reader->number("min_draft_deg");
  rules.clamp_margin_mm = reader->number("clamp_margin_mm");
  rules.min_thickness_fraction = reader->number_or("min_thickness_fraction", rules.min_thickness_fraction);
  if (!(rules.min_thickness_fraction > 0.0 && rules.min_thickness_fraction < 1.0)) {
    reader->fail("min_thickness_fraction",
                 fmt::format("must be in (0, 1), got {}", rules.min_thickness_fraction));
  }
  if (!(rules.min_draft_deg >= 0.0 && rules.min_draft_deg < 90.0)) {
    reader->fail("min_draft_deg", fmt::format("must be in [0, 90), got {}", rules.min_draft_deg));
  }
  const double half_area = std::min(machine.working_area_x_mm, machine.working_area_y_mm) / 2.0;
  if (!(rules.clamp_margin_mm >= 0.0 && rules.clamp_margin_mm < half_area)) {
    reader->fail("clamp_margin_mm", fmt::format("must be >= 0 and < half the working area ({:g}), got {}",
                                                half_area, rules.clamp_margin_mm));
  }
  reader->finish();
}

void parse_machine_extras(base::ObjectReader& r, MachineProfile& machine)
{
  parse_machine_kit(r, machine);
  parse_machine_formability(r, machine);
}

/// The common part: schema, name, every number field with its check, then the profile's own keys;
/// every other key is an error. Read with base's strict reader, reported as InputError.
template <typename Profile>
Profile parse_profile(const std::function<json()>& read, const std::string& source,
                      const std::vector<NumberField<Profile>>& fields,
                      const std::function<void(base::ObjectReader&, Profile&)>& parse_others)
{
  try {
    const json document = read();
    base::ObjectReader r(document, source);
    const json* schema = r.optional_value("schema");
    if (schema == nullptr) {
      r.fail("schema", fmt::format("missing (this build reads schema {})", profile_schema_version));
    }
    if (!schema->is_number_integer() || schema->get<long>() != profile_schema_version) {
      r.fail("schema", fmt::format("{} is not supported (this build reads schema {})", schema->dump(),
                                   profile_schema_version));
    }
    Profile profile;
    profile.name = fs::path(source).stem().string();
    if (auto name = r.optional_string("name")) {
      if (name->empty()) {
        r.fail("name", "must be a non-empty string");
      }
      profile.name = *name;
    }
    for (const auto& field : fields) {
      profile.*field.member = r.number(field.key);
    }
    for (const auto& field : fields) {
      if (const char* problem = field.check(profile.*field.member, profile)) {
        r.fail(field.key, fmt::format("{}, got {}", problem, profile.*field.member));
      }
    }
    parse_others(r, profile);
    r.finish();
    // The canonical dump: keys sorted (nlohmann's object is a std::map), no whitespace.
    profile.content_hash = fnv1a64_hex(document.dump());
    return profile;
  } catch (const base::JsonError& e) {
    throw InputError(e.what());
  }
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
  fs::path file = config_dir / folder / (name_or_path + ".json");
  std::error_code ec;
  if (!fs::exists(file, ec)) {
    // A mistyped name: say which names there are instead of only the file that is not.
    std::vector<std::string> names;
    for (fs::directory_iterator it(config_dir / folder, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->path().extension() == ".json") {
        names.push_back(it->path().stem().string());
      }
    }
    std::sort(names.begin(), names.end());
    const std::string singular(folder, std::strlen(folder) - 1);  // "materials" -> "material"
    throw InputError(fmt::format("{}: no {} profile '{}' ({})", file.string(), singular, name_or_path,
                                 names.empty() ? fmt::format("{} has none", (config_dir / folder).string())
                                               : fmt::format("there are: {}", fmt::join(names, ", "))));
  }
  return file;
}

/// A material profile from `read`, which parses the document (text or file).
MaterialProfile read_material_profile(const std::function<json()>& read, const std::string& source_name)
{
  return parse_profile<MaterialProfile>(
      read, source_name, material_fields(), [](base::ObjectReader& r, MaterialProfile& profile) {
        // Written by `thermoform-sim calibrate`: where the fitted values came from.
        if (auto from = r.optional_object("calibrated_from")) {
          // The rest of the record (grid, residual) is for the reader; only the hash is checked.
          profile.calibrated_from_measurement_hash = from->string("measurement_hash");
        }
        const json* surface_value = r.optional_value("surface");
        if (surface_value == nullptr) {
          r.fail("surface", "missing (smooth or rough)");
        }
        const json& surface = *surface_value;
        const auto named =
            surface.is_string() ? base::from_name<MoldSurface>(surface.get<std::string>()) : std::nullopt;
        if (!named) {
          r.fail("surface", fmt::format("must be \"smooth\" or \"rough\", got {}", surface.dump()));
        }
        profile.surface = *named;
      });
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
  return read_material_profile([&] { return base::parse_json_text(json_text, source_name); }, source_name);
}

MaterialProfile load_material_profile(const fs::path& file)
{
  return read_material_profile([&] { return base::read_json_file(file); }, file.string());
}

MachineProfile parse_machine_profile(const std::string& json_text, const std::string& source_name)
{
  return parse_profile<MachineProfile>([&] { return base::parse_json_text(json_text, source_name); },
                                       source_name, machine_fields(), parse_machine_extras);
}

MachineProfile load_machine_profile(const fs::path& file)
{
  return parse_profile<MachineProfile>([&] { return base::read_json_file(file); }, file.string(),
                                       machine_fields(), parse_machine_extras);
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
