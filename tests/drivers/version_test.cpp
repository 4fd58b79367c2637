#include "thermoform/drivers/version.hpp"

#include <gtest/gtest.h>

TEST(DriversVersion, MatchesTheProjectVersion)
{
  EXPECT_EQ(thermoform::drivers::version(), THERMOFORM_PROJECT_VERSION);
}
