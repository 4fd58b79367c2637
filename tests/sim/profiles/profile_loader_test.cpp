// Machine and material profiles: the shipped files, strict validation, the content hash.

#include "thermoform/sim/profile_loader.hpp"

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "support/mold_test_meshes.hpp"

using namespace thermoform::sim;
using test_meshes::TempDir;

namespace {

const std::filesystem::path config_dir = std::filesystem::path(THERMOFORM_SOURCE_DIR) / "config";

nlohmann::json shipped(const std::string& relative)
{
  std::ifstream in(config_dir / relative);
  return nlohmann::json::parse(in);
}

std::string material_error(const nlohmann::json& document)
{
  try {
    (void)parse_material_profile(document.dump(), "m.json");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

std::string machine_error(const nlohmann::json& document)
{
  try {
    (void)parse_machine_profile(document.dump(), "machine.json");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

}  // namespace

TEST(ProfileLoader, ShippedMaterialHasThePapersValues)
{
  const MaterialProfile m = resolve_material("pe-1mm", config_dir);
  EXPECT_EQ(m.name, "pe-1mm");
  EXPECT_EQ(m.youngs_modulus_pa, 1e6);
  EXPECT_EQ(m.poisson_ratio, 0.5);
  EXPECT_EQ(m.yield_stress_pa, 220.0);
  EXPECT_EQ(m.hardening_pa, 1000.0);
  EXPECT_EQ(m.thickness_mm, 1.0);
  EXPECT_EQ(m.repulsion_n_per_m3, 5e8);
  EXPECT_EQ(m.friction, 0.8);
  EXPECT_EQ(m.surface, MoldSurface::smooth);
  EXPECT_EQ(m.heat_seconds, 300.0);
  EXPECT_EQ(m.transfer_limit_seconds, 20.0);
  EXPECT_EQ(m.vacuum_hold_seconds, 30.0);
  EXPECT_EQ(m.content_hash.size(), 16u);
  const MaterialProfile rough = resolve_material("pe-1mm-rough", config_dir);
  EXPECT_EQ(rough.surface, MoldSurface::rough);
  EXPECT_NE(rough.content_hash, m.content_hash);
}

TEST(ProfileLoader, ShippedMachineIsThePapersFormer)
{
  const MachineProfile m = resolve_machine("paper-former", config_dir);
  EXPECT_EQ(m.name, "paper-former");
  EXPECT_EQ(m.working_area_x_mm, 110.0);
  EXPECT_EQ(m.working_area_y_mm, 110.0);
  EXPECT_EQ(m.sheet_x_mm, 130.0);
  EXPECT_EQ(m.sheet_y_mm, 130.0);
  EXPECT_EQ(m.vent_opening_mm, 1.0);
  EXPECT_EQ(m.vent_channel_mm, 3.0);
  EXPECT_EQ(m.vent_channel_depth_mm, 3.0);
  EXPECT_EQ(m.vent_flow_cm3_per_s, 100.0);
  EXPECT_GT(m.sheet_start_height_mm, m.max_draw_depth_mm - 1e-9);
}

TEST(ProfileLoader, ResolvesNamesAndPaths)
{
  TempDir dir;
  const auto file = dir.write("custom.json", shipped("materials/pe-1mm.json").dump(2));
  EXPECT_EQ(resolve_material(file.string(), "/nonexistent").heat_seconds, 300.0);
  // A name without a path is looked up in <config>/materials/.
  try {
    (void)resolve_material("pe-2mm", dir.path());
    FAIL() << "no error for a missing profile";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), (dir.path() / "materials" / "pe-2mm.json").string() +
                                             ": no material profile 'pe-2mm' (" +
                                             (dir.path() / "materials").string() + " has none)");
  }
  // With profiles there, the error lists them (a mistyped name).
  (void)dir.write("materials/pe-1mm.json", shipped("materials/pe-1mm.json").dump(2));
  (void)dir.write("materials/abs-2mm.json", shipped("materials/pe-1mm.json").dump(2));
  try {
    (void)resolve_material("pe-2mm", dir.path());
    FAIL() << "no error for a missing profile";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), (dir.path() / "materials" / "pe-2mm.json").string() +
                                             ": no material profile 'pe-2mm' (there are: abs-2mm, pe-1mm)");
  }
}

TEST(ProfileLoader, TheNameDefaultsToTheFileStem)
{
  TempDir dir;
  auto document = shipped("machines/paper-former.json");
  document.erase("name");
  const auto file = dir.write("machines/my-former.json", document.dump());
  EXPECT_EQ(resolve_machine("my-former", dir.path()).name, "my-former");
}

TEST(ProfileLoader, UnknownAndMissingKeysAreErrors)
{
  auto document = shipped("materials/pe-1mm.json");
  document["youngs_modulus"] = 1e6;
  EXPECT_EQ(material_error(document), "m.json: youngs_modulus: unknown key");
  document = shipped("materials/pe-1mm.json");
  document.erase("friction");
  EXPECT_EQ(material_error(document), "m.json: friction: missing");
  document = shipped("materials/pe-1mm.json");
  document.erase("schema");
  EXPECT_EQ(material_error(document), "m.json: schema: missing (this build reads schema 1)");
  document["schema"] = 2;
  EXPECT_EQ(material_error(document), "m.json: schema: 2 is not supported (this build reads schema 1)");
  auto machine = shipped("machines/paper-former.json");
  machine["heat_seconds"] = 300;
  EXPECT_EQ(machine_error(machine), "machine.json: heat_seconds: unknown key");
}

TEST(ProfileLoader, InvalidMaterialValuesNameTheField)
{
  const auto base = shipped("materials/pe-1mm.json");
  auto with = [&](const char* key, const nlohmann::json& value) {
    auto document = base;
    document[key] = value;
    return material_error(document);
  };
  EXPECT_EQ(with("poisson_ratio", 0.6), "m.json: poisson_ratio: must be in (0, 0.5], got 0.6");
  EXPECT_EQ(with("poisson_ratio", 0.0), "m.json: poisson_ratio: must be in (0, 0.5], got 0");
  EXPECT_EQ(with("poisson_ratio", 0.5), "");
  EXPECT_EQ(with("youngs_modulus_pa", -1.0), "m.json: youngs_modulus_pa: must be > 0, got -1");
  EXPECT_EQ(with("heat_seconds", 0), "m.json: heat_seconds: must be > 0, got 0");
  EXPECT_EQ(with("friction", -0.1), "m.json: friction: must be >= 0, got -0.1");
  EXPECT_EQ(with("thickness_mm", "1"), "m.json: thickness_mm: expected a number, got string");
  EXPECT_EQ(with("surface", "bumpy"), "m.json: surface: must be \"smooth\" or \"rough\", got \"bumpy\"");
  // JSON has no NaN; the nearest thing a file can hold is null or an overflowing literal.
  EXPECT_EQ(with("yield_stress_pa", nullptr), "m.json: yield_stress_pa: expected a number, got null");
  auto overflow = base.dump();
  overflow.replace(overflow.find("220.0"), 5, "1e999");
  try {
    (void)parse_material_profile(overflow, "m.json");
    FAIL() << "an overflowing number was accepted";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), "m.json: not valid JSON (number overflow parsing '1e999')");
  }
}

TEST(ProfileLoader, InvalidMachineValuesNameTheField)
{
  const auto base = shipped("machines/paper-former.json");
  auto with = [&](const char* key, const nlohmann::json& value) {
    auto document = base;
    document[key] = value;
    return machine_error(document);
  };
  EXPECT_EQ(with("working_area_x_mm", -110), "machine.json: working_area_x_mm: must be > 0, got -110");
  EXPECT_EQ(with("sheet_x_mm", 100), "machine.json: sheet_x_mm: must be >= working_area_x_mm, got 100");
  EXPECT_EQ(with("max_draw_depth_mm", 70),
            "machine.json: max_draw_depth_mm: must be > 0 and <= sheet_start_height_mm, got 70");
  EXPECT_EQ(with("vent_channel_mm", 0.5),
            "machine.json: vent_channel_mm: must be >= vent_opening_mm, got 0.5");
  EXPECT_EQ(with("plate_hole_diameter_mm", 12),
            "machine.json: plate_hole_diameter_mm: must be > 0 and < plate_hole_pitch_mm, got 12");
}

TEST(ProfileLoader, BadJsonIsOneLine)
{
  const std::string error = [] {
    try {
      (void)parse_machine_profile("{\"schema\": 1,", "machine.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  EXPECT_EQ(error.rfind("machine.json: line 1, column 14: not valid JSON (", 0), 0u) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
  EXPECT_EQ(machine_error(nlohmann::json::array()), "machine.json: expected an object, got array");
}

TEST(ProfileLoader, ContentHashIsStableAndFollowsTheContent)
{
  const auto document = shipped("materials/pe-1mm.json");
  const std::string hash = parse_material_profile(document.dump(), "a.json").content_hash;
  // Formatting and key order do not change it; the file name does not either.
  EXPECT_EQ(parse_material_profile(document.dump(4), "b.json").content_hash, hash);
  std::string reordered = "{";
  std::vector<std::string> keys;
  for (const auto& [key, value] : document.items()) {
    keys.insert(keys.begin(), key);  // reverse order
  }
  for (std::size_t i = 0; i < keys.size(); ++i) {
    reordered += (i ? "," : "") + nlohmann::json(keys[i]).dump() + ":" + document[keys[i]].dump();
  }
  reordered += "}";
  EXPECT_EQ(parse_material_profile(reordered, "c.json").content_hash, hash);
  // Any value change does.
  auto changed = document;
  changed["heat_seconds"] = 301.0;
  EXPECT_NE(parse_material_profile(changed.dump(), "a.json").content_hash, hash);
  // A known FNV-1a 64 value pins the algorithm (the hash of "a" is af63dc4c8601ec8c).
  EXPECT_EQ(fnv1a64_hex("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(fnv1a64_hex(""), "cbf29ce484222325");
}

TEST(ProfileLoader, ConfigDirComesFromTheEnvironmentFirst)
{
  const char* previous = std::getenv("THERMOFORM_CONFIG_DIR");
  const std::string saved = previous ? previous : "";
  ::setenv("THERMOFORM_CONFIG_DIR", "/some/where", 1);
  EXPECT_EQ(default_config_dir(), std::filesystem::path("/some/where"));
  ::unsetenv("THERMOFORM_CONFIG_DIR");
  // In a build tree the source tree's config/ is the default.
  EXPECT_TRUE(std::filesystem::equivalent(default_config_dir(), config_dir));
  if (previous) {
    ::setenv("THERMOFORM_CONFIG_DIR", saved.c_str(), 1);
  }
}
