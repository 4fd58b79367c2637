#include "thermoform/protocol/jsonrpc.hpp"

#include <gtest/gtest.h>

using namespace thermoform::protocol;

namespace {
ErrorCode code_of(std::string_view line)
{
  try {
    (void)parse_request(line);
  } catch (const RpcError& e) {
    return e.code();
  }
  return ErrorCode::internal_error;  // "no error" sentinel: never expected below
}
}  // namespace

TEST(ParseRequest, ValidRequestAndNotification)
{
  auto r = parse_request(R"({"jsonrpc":"2.0","id":7,"method":"job.get","params":{"id":"j1"}})");
  EXPECT_EQ(r.method, "job.get");
  ASSERT_TRUE(r.id.has_value());
  EXPECT_EQ(*r.id, 7);
  EXPECT_EQ(r.params["id"], "j1");
  auto n = parse_request(R"({"jsonrpc":"2.0","method":"server.info"})");
  EXPECT_FALSE(n.id.has_value());
  EXPECT_TRUE(n.params.is_object());
  auto s = parse_request(R"({"jsonrpc":"2.0","id":"abc","method":"x","params":[1]})");
  EXPECT_EQ(*s.id, "abc");
}

TEST(ParseRequest, EveryBadKindGetsTheRightCode)
{
  EXPECT_EQ(code_of("{not json"), ErrorCode::parse_error);
  EXPECT_EQ(code_of(""), ErrorCode::parse_error);
  EXPECT_EQ(code_of("{\"jsonrpc\":\"2.0\",\"method\":\"\xC3(\"}"), ErrorCode::parse_error);
  EXPECT_EQ(code_of("[1,2]"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of("42"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"id":1,"method":"x"})"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"jsonrpc":"1.0","id":1,"method":"x"})"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"jsonrpc":"2.0","id":1})"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"jsonrpc":"2.0","id":1,"method":5})"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"jsonrpc":"2.0","id":{},"method":"x"})"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"jsonrpc":"2.0","id":1,"method":"x","params":3})"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"jsonrpc":"2.0","id":1,"method":"x","extra":3})"), ErrorCode::invalid_request);
}

TEST(ParseRequest, InvalidRequestCarriesTheIdForTheReply)
{
  try {
    (void)parse_request(R"({"jsonrpc":"2.0","id":"q9","method":1})");
    FAIL() << "accepted a numeric method";
  } catch (const RpcError& e) {
    EXPECT_EQ(e.data()["id"], "q9");
  }
}

TEST(Messages, RoundTripThroughParseIncoming)
{
  auto result = make_result(3, Json{{"ok", true}});
  EXPECT_EQ(result.back(), '\n');
  EXPECT_EQ(result.find('\n'), result.size() - 1) << "one message, one line";
  auto in = parse_incoming(result.substr(0, result.size() - 1));
  ASSERT_TRUE(in.response);
  EXPECT_EQ(in.response->id, 3);
  EXPECT_EQ((*in.response->result)["ok"], true);

  auto error = make_error("a", ErrorCode::job_not_found, "no job j9", Json{{"id", "j9"}});
  auto err = parse_incoming(error);
  ASSERT_TRUE(err.response && err.response->error);
  EXPECT_EQ(err.response->error->code(), ErrorCode::job_not_found);
  EXPECT_STREQ(err.response->error->what(), "no job j9");
  EXPECT_EQ(Json::parse(error)["error"]["code"], -32001);

  auto note = parse_incoming(make_notification("job.state", Json{{"id", "j1"}}));
  ASSERT_TRUE(note.notification);
  EXPECT_EQ(note.notification->method, "job.state");
  EXPECT_FALSE(note.notification->id);
}

TEST(Messages, InvalidUtf8InPayloadDoesNotThrowOnSerialise)
{
  std::string s = make_result(1, Json{{"path", std::string("bad\xFF")}});
  EXPECT_TRUE(Json::accept(s));
}

TEST(Params, AStrictReadingErrorBecomesTheCodeWithTheFieldBelowTheRoot)
{
  const Json p{{"id", 5}};
  try {
    (void)thermoform::base::ObjectReader(p, "", "params").string("id");
    FAIL();
  } catch (const thermoform::base::JsonError& base_error) {
    const RpcError e = to_rpc_error(base_error, ErrorCode::invalid_params);
    EXPECT_EQ(e.code(), ErrorCode::invalid_params);
    EXPECT_STREQ(e.what(), "params.id: expected a string, got number");
    EXPECT_EQ(e.data()["field"], "id");
  }
  const RpcError nested = to_rpc_error(
      thermoform::base::JsonError("", "job.plan.grid_mm", "expected a number"), ErrorCode::invalid_job);
  EXPECT_EQ(nested.code(), ErrorCode::invalid_job);
  EXPECT_EQ(nested.data()["field"], "plan.grid_mm");
  EXPECT_EQ(to_rpc_error(thermoform::base::JsonError("", "job", "expected an object"), ErrorCode::invalid_job)
                .data()["field"],
            "job")
      << "the root itself is the field";
}

TEST(ErrorCodes, TheWireCarriesTheCodesIntegerBothWays)
{
  // The values themselves are pinned in tests/base/error_code_test.cpp.
  for (auto code : {ErrorCode::parse_error, ErrorCode::internal_error, ErrorCode::device_error}) {
    auto line = make_error(1, code, "m");
    EXPECT_EQ(Json::parse(line)["error"]["code"], static_cast<int>(code));
    auto in = parse_incoming(line);
    ASSERT_TRUE(in.response && in.response->error);
    EXPECT_EQ(in.response->error->code(), code);
  }
  EXPECT_EQ(Json::parse(make_error(1, ErrorCode::device_error, "m"))["error"]["code"], -32008);
}

TEST(JsonRpc, MistypedMembersOfAReplyAreInvalidRequestsNotJsonExceptions)
{
  // Fuzz findings (tests/fuzz/regressions/fuzz_rpc): json's type_error escaped parse_incoming.
  const char* lines[] = {
      R"({"jsonrpc":{"code":-65200},"id":1,"result":1})",
      R"({"jsonrpc":"2.0","id":1,"error":{"code":"x","message":"m"}})",
      R"({"jsonrpc":"2.0","id":1,"error":{"code":1e300,"message":"m"}})",
      R"({"jsonrpc":"2.0","id":1,"error":{"code":-32000,"message":7}})",
  };
  for (const char* line : lines) {
    try {
      (void)parse_incoming(line);
      ADD_FAILURE() << "accepted " << line;
    } catch (const RpcError& e) {
      EXPECT_EQ(e.code(), ErrorCode::invalid_request) << line;
    }
  }
}

TEST(JsonRpc, ANumberTooLargeForADoubleIsAParseError)
{
  // Fuzz finding (tests/fuzz/regressions/fuzz_rpc): json's out_of_range escaped both parsers.
  for (auto parse : {+[](std::string_view l) { (void)parse_request(l); },
                     +[](std::string_view l) { (void)parse_incoming(l); }}) {
    try {
      parse(R"({"jsonrpc":"2.0","id":1,"method":"x","params":[1e99999]})");
      ADD_FAILURE() << "accepted";
    } catch (const RpcError& e) {
      EXPECT_EQ(e.code(), ErrorCode::parse_error);
      EXPECT_STREQ(e.what(), "message is not valid JSON (a number out of range)");
    }
  }
}
