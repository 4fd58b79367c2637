// sim/include/thermoform/sim/ is the API the daemon and the apps compile against: it may include
// only itself and standard or third-party library headers, never sim's concern folders, and not the
// sparse solver (the daemon must not compile it).
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include <gtest/gtest.h>

namespace fs = std::filesystem;

TEST(SimPublicApi, HeadersIncludeOnlyTheApiAndNoSolver)
{
  const fs::path api = fs::path(THERMOFORM_SOURCE_DIR) / "sim" / "include" / "thermoform" / "sim";
  const std::regex include(R"(^\s*#\s*include\s*([<"])([^">]+)[">])");
  int headers = 0;
  for (const fs::directory_entry& entry : fs::directory_iterator(api)) {
    ++headers;
    std::ifstream in(entry.path());
    std::string line;
    while (std::getline(in, line)) {
      std::smatch m;
      if (!std::regex_search(line, m, include)) {
        continue;
      }
      const std::string name = m[2];
      if (m[1] == "\"") {
        EXPECT_EQ(name.rfind("thermoform/", 0), 0u)
            << entry.path().filename() << " includes \"" << name << '"';
      }
      EXPECT_EQ(name.find("Sparse"), std::string::npos) << entry.path().filename() << " includes " << name;
      EXPECT_EQ(name.find("CGAL"), std::string::npos) << entry.path().filename() << " includes " << name;
      EXPECT_EQ(name.find("OpenMesh"), std::string::npos) << entry.path().filename() << " includes " << name;
    }
  }
  EXPECT_GE(headers, 8);
}
