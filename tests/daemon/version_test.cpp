#include "thermoform/daemon_core/version.hpp"

#include <string>

#include <gtest/gtest.h>

TEST(DaemonVersion, BannerNamesEveryLinkedComponent)
{
  const std::string banner = thermoform::daemon_core::version_banner();
  const std::string v = THERMOFORM_PROJECT_VERSION;
  EXPECT_EQ(banner, "thermoformd " + v + " (sim " + v + ", drivers " + v + ", protocol " + v + ")");
}
