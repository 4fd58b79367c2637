// Reading the user's vent file: a plan's own vents.json reads back, and every mistake is one line naming
// the file and the field.

#include "pockets/user_vents.hpp"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/sim/errors.hpp"

#include "support/mold_test_meshes.hpp"

namespace thermoform::sim {
namespace {

namespace fs = std::filesystem;

fs::path write(const fs::path& dir, const std::string& name, const std::string& text)
{
  std::ofstream(dir / name) << text;
  return dir / name;
}

std::string error_of(const fs::path& file)
{
  try {
    (void)read_user_vents(file);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(UserVents, APlansOwnVentsFileReadsBack)
{
  const test_meshes::TempDir dir;
  const fs::path file = write(dir.path(), "vents.json", R"({
    "coordinates": "model", "opening_diameter_mm": 0.8, "channel_diameter_mm": 2.0,
    "channel_depth_mm": 3.0, "plate_vented_pockets": 0, "warnings": [],
    "vents": [{"pocket_id": 3, "pocket_volume_mm3": 52.1, "position": [1.5, -2.0, 10.0],
               "normal": [0, 0, 1], "position_machine_mm": [0, 0, 10], "holes_needed": 1},
              {"position": [4, 5, 6]}]})");
  const auto vents = read_user_vents(file);
  ASSERT_EQ(vents.size(), 2u);
  EXPECT_EQ(vents[0], Eigen::Vector3d(1.5, -2.0, 10.0));
  EXPECT_EQ(vents[1], Eigen::Vector3d(4.0, 5.0, 6.0));
  EXPECT_TRUE(read_user_vents(write(dir.path(), "none.json", R"({"vents": []})")).empty());
}

TEST(UserVents, MistakesNameTheFileAndTheField)
{
  const test_meshes::TempDir dir;
  const auto check = [&](const std::string& name, const std::string& text, const std::string& field) {
    const fs::path file = write(dir.path(), name, text);
    const std::string message = error_of(file);
    EXPECT_NE(message.find(file.string()), std::string::npos) << message;
    EXPECT_NE(message.find(field), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
  };
  check("no_position.json", R"({"vents": [{"normal": [0, 0, 1]}]})", "vents[0].position");
  check("two_numbers.json", R"({"vents": [{"position": [1, 2]}]})", "vents[0].position");
  check("typo.json", R"({"vents": [{"position": [1, 2, 3], "postion": [1, 2, 3]}]})", "postion");
  check("machine.json", R"({"coordinates": "machine", "vents": []})", "coordinates");
  check("not_list.json", R"({"vents": {"position": [1, 2, 3]}})", "vents");
  check("broken.json", R"({"vents": [)", "broken.json");
  EXPECT_NE(error_of(dir.path() / "absent.json").find("absent.json"), std::string::npos);
}

}  // namespace
}  // namespace thermoform::sim
