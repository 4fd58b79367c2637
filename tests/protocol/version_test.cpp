#include "thermoform/protocol/version.hpp"

#include <gtest/gtest.h>

TEST(ProtocolVersion, MatchesTheProjectVersion)
{
  EXPECT_EQ(thermoform::protocol::version(), THERMOFORM_PROJECT_VERSION);
}
