#include "thermoform/sim/version.hpp"

#include <gtest/gtest.h>

TEST(SimVersion, MatchesTheProjectVersion)
{
  EXPECT_EQ(thermoform::sim::version(), THERMOFORM_PROJECT_VERSION);
}
