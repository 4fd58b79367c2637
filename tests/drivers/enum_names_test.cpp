// The names drivers' enums are known by in config files, the control socket and logs: they must not
// change when the tables move.
#include <gtest/gtest.h>

#include "thermoform/drivers/device_config.hpp"
#include "thermoform/drivers/machine_io.hpp"
#include "thermoform/drivers/signals.hpp"
#include "thermoform/drivers/simulated_former.hpp"

namespace thermoform::drivers {
namespace {

TEST(DriversEnumNames, SignalsKeepTheirConfigNames)
{
  const char* expected[] = {"heater", "pump",         "clip_height_mm", "container_present",
                            "estop",  "sheet_temp_c", "vacuum_kpa"};
  for (std::size_t i = 0; i < all_signals.size(); ++i) {
    EXPECT_EQ(base::name_of(all_signals[i]), expected[i]);
    EXPECT_EQ(base::from_name<Signal>(expected[i]), all_signals[i]);
  }
  EXPECT_FALSE(base::from_name<Signal>("Heater"));
}

TEST(DriversEnumNames, DriverKindsConnectionStatesAndOperatorActions)
{
  EXPECT_EQ(base::name_of(DriverKind::mock), "mock");
  EXPECT_EQ(base::name_of(DriverKind::modbus_tcp), "modbus_tcp");
  EXPECT_EQ(base::name_of(DriverKind::modbus_rtu), "modbus_rtu");
  EXPECT_EQ(base::name_of(DriverKind::gpio), "gpio");
  EXPECT_EQ(base::from_name<DriverKind>("serial_clip_sensor"), DriverKind::serial_clip_sensor);
  EXPECT_EQ(base::name_of(ConnectionState::connected), "connected");
  EXPECT_EQ(base::name_of(ConnectionState::reconnecting), "reconnecting");
  EXPECT_EQ(base::name_of(ConnectionState::disconnected), "disconnected");
  EXPECT_EQ(base::from_name<OperatorAction>("prepare_heating"), OperatorAction::prepare_heating);
  EXPECT_EQ(base::from_name<OperatorAction>("raise_clip_load_container_lower_clip"),
            OperatorAction::raise_clip_load_container_lower_clip);
  EXPECT_EQ(base::name_of(OperatorAction::remove_part), "remove_part");
  EXPECT_FALSE(base::from_name<OperatorAction>("remove"));
}

TEST(DriversEnumNames, ErrorCodesAreTheBaseEnumWithTheDriverNames)
{
  static_assert(std::is_same_v<ErrorCode, base::ErrorCode>);
  EXPECT_EQ(base::name_of(ErrorCode::timeout), "timeout");
  EXPECT_EQ(base::name_of(ErrorCode::output_mismatch), "output_mismatch");
  EXPECT_EQ(Error{}.code, ErrorCode::io_error);
}

}  // namespace
}  // namespace thermoform::drivers
