#include "thermoform/base/error_code.hpp"

#include <set>
#include <string_view>

#include <gtest/gtest.h>

namespace thermoform::base {
namespace {

int wire(ErrorCode code)
{
  return static_cast<int>(code);
}

TEST(ErrorCode, JsonRpcCodesKeepTheirWireIntegers)
{
  EXPECT_EQ(wire(ErrorCode::parse_error), -32700);
  EXPECT_EQ(wire(ErrorCode::invalid_request), -32600);
  EXPECT_EQ(wire(ErrorCode::method_not_found), -32601);
  EXPECT_EQ(wire(ErrorCode::invalid_params), -32602);
  EXPECT_EQ(wire(ErrorCode::internal_error), -32603);
  EXPECT_EQ(wire(ErrorCode::job_not_found), -32001);
  EXPECT_EQ(wire(ErrorCode::invalid_state), -32002);
  EXPECT_EQ(wire(ErrorCode::machine_faulted), -32003);
  EXPECT_EQ(wire(ErrorCode::machine_busy), -32004);
  EXPECT_EQ(wire(ErrorCode::profile_mismatch), -32005);
  EXPECT_EQ(wire(ErrorCode::unsafe_inputs), -32006);
  EXPECT_EQ(wire(ErrorCode::invalid_job), -32007);
  EXPECT_EQ(wire(ErrorCode::device_error), -32008);
  EXPECT_EQ(wire(ErrorCode::overloaded), -32009);
}

TEST(ErrorCode, DriverKindsSitInTheServerRangeAfterTheApplicationCodes)
{
  for (auto code :
       {ErrorCode::timeout, ErrorCode::disconnected, ErrorCode::device_exception, ErrorCode::bad_reply,
        ErrorCode::io_error, ErrorCode::unsupported, ErrorCode::invalid_argument, ErrorCode::output_mismatch,
        ErrorCode::stale, ErrorCode::interrupted}) {
    EXPECT_LE(wire(code), -32020) << name_of(code);
    EXPECT_GE(wire(code), -32099) << name_of(code);
  }
  EXPECT_EQ(wire(ErrorCode::timeout), -32020);
  EXPECT_EQ(wire(ErrorCode::stale), -32028);
  EXPECT_EQ(wire(ErrorCode::interrupted), -32029);
}

TEST(ErrorCode, EveryValueHasOneNameThatReadsBack)
{
  std::set<int> values;
  std::set<std::string_view> names;
  for (const auto& entry : enum_names(ErrorCode{})) {
    EXPECT_TRUE(values.insert(wire(entry.value)).second) << entry.name << ": value listed twice";
    EXPECT_TRUE(names.insert(entry.name).second) << entry.name << ": name listed twice";
    EXPECT_EQ(name_of(entry.value), entry.name);
    EXPECT_EQ(from_name<ErrorCode>(entry.name), entry.value);
  }
  EXPECT_EQ(name_of(ErrorCode::profile_mismatch), "profile_mismatch");
  EXPECT_EQ(name_of(ErrorCode::device_exception), "device_exception");
  EXPECT_EQ(name_of(static_cast<ErrorCode>(-1)), "unknown");
}

}  // namespace
}  // namespace thermoform::base
