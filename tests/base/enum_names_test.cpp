#include "thermoform/base/enum_names.hpp"

#include <array>

#include <gtest/gtest.h>

#include "thermoform/base/version.hpp"

namespace {

enum class Fruit { apple, pear, plum };

constexpr std::array<thermoform::base::EnumName<Fruit>, 2> enum_names(Fruit)
{
  return {{{Fruit::apple, "apple"}, {Fruit::pear, "pear"}}};
}

}  // namespace

TEST(EnumNames, NamesAValueAndReadsItBack)
{
  EXPECT_EQ(thermoform::base::name_of(Fruit::pear), "pear");
  EXPECT_EQ(thermoform::base::from_name<Fruit>("apple"), Fruit::apple);
}

TEST(EnumNames, AValueOutsideTheTableIsUnknownAndAnUnknownNameIsNone)
{
  EXPECT_EQ(thermoform::base::name_of(Fruit::plum), "unknown");
  EXPECT_FALSE(thermoform::base::from_name<Fruit>("Pear").has_value());
  EXPECT_FALSE(thermoform::base::from_name<Fruit>("").has_value());
}

TEST(EnumNames, WorksAtCompileTime)
{
  static_assert(thermoform::base::name_of(Fruit::apple) == "apple");
  static_assert(*thermoform::base::from_name<Fruit>("pear") == Fruit::pear);
}

TEST(BaseVersion, MatchesTheProjectVersion)
{
  EXPECT_EQ(thermoform::base::version(), THERMOFORM_PROJECT_VERSION);
}
