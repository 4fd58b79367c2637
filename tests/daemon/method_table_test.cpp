// The daemon's method table is the one list of its methods: server.info returns it, every entry
// is answered, and docs/protocol.md's method table names the same methods and params in its order.
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/daemon_fixture.hpp"

using namespace thermoform::daemon_core;
using namespace thermoform::daemon_core::testing;
using thermoform::protocol::ErrorCode;
using thermoform::protocol::Json;
using thermoform::protocol::RpcError;

namespace {

/// "job.submit(job, base_dir?)": a method and its params as docs/protocol.md writes them.
std::string signature(std::string_view name, const std::vector<std::string>& params)
{
  std::string out = std::string(name) + "(";
  for (std::size_t i = 0; i < params.size(); ++i) {
    out += (i == 0 ? "" : ", ") + params[i];
  }
  return out + ")";
}

std::vector<std::string> table_signatures()
{
  std::vector<std::string> out;
  for (const auto& method : Daemon::methods()) {
    std::vector<std::string> params;
    for (const auto& param : method.params) {
      params.push_back(std::string(param.name) + (param.required ? "" : "?"));
    }
    out.push_back(signature(method.name, params));
  }
  return out;
}

/// The rows of the table under "## Methods": "| `job.get` | `{id}` | ... |".
std::vector<std::string> documented_signatures()
{
  std::ifstream in(THERMOFORM_SOURCE_DIR "/docs/protocol.md");
  EXPECT_TRUE(in) << "docs/protocol.md";
  std::vector<std::string> out;
  bool in_methods = false;
  const std::regex row(R"(^\| `([a-z_.]+)` \| ([^|]*) \|)");
  // A param is a name right after "{" or ", " of the params cell, "?" when optional; quoted
  // strings (["job","machine"]) are values, not names.
  const std::regex param(R"([{,]\s*([a-z_]+)(\?)?)");
  const std::regex quoted(R"("[^"]*")");
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with("## ")) {
      in_methods = line == "## Methods";
      continue;
    }
    std::smatch m;
    if (!in_methods || !std::regex_search(line, m, row)) {
      continue;
    }
    const std::string cell = std::regex_replace(m[2].str(), quoted, "");
    std::vector<std::string> params;
    for (auto it = std::sregex_iterator(cell.begin(), cell.end(), param); it != std::sregex_iterator();
         ++it) {
      params.push_back((*it)[1].str() + (*it)[2].str());
    }
    out.push_back(signature(m[1].str(), params));
  }
  return out;
}

std::string test_name()
{
  return ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

}  // namespace

TEST(MethodTable, DocsListTheTablesMethodsAndParamsInItsOrder)
{
  const auto documented = documented_signatures();
  ASSERT_FALSE(documented.empty()) << "no method rows found under \"## Methods\" in docs/protocol.md";
  EXPECT_EQ(documented, table_signatures()) << "docs/protocol.md's method table and Daemon::methods() differ";
}

TEST(MethodTable, TheDocsReaderSeesOptionalParamsAndIgnoresQuotedValues)
{
  // Guards the comparison above: these are rows as the doc writes them.
  EXPECT_EQ(table_signatures().back(), "events.subscribe(topics?, job?)");
  const auto documented = documented_signatures();
  ASSERT_FALSE(documented.empty());
  EXPECT_EQ(documented.back(), "events.subscribe(topics?, job?)");
  EXPECT_EQ(documented.front(), "server.info()");
}

TEST(MethodTable, ServerInfoListsExactlyTheTable)
{
  DaemonFixture f(test_name());
  f.start();
  const Json info = f.client()->call("server.info");
  ASSERT_TRUE(info.contains("methods"));
  const auto& table = Daemon::methods();
  ASSERT_EQ(info["methods"].size(), table.size());
  for (std::size_t i = 0; i < table.size(); ++i) {
    const Json& listed = info["methods"][i];
    EXPECT_EQ(listed["name"], table[i].name);
    EXPECT_EQ(listed["summary"], table[i].summary);
    EXPECT_FALSE(listed["summary"].get<std::string>().empty()) << table[i].name;
    ASSERT_EQ(listed["params"].size(), table[i].params.size()) << table[i].name;
    for (std::size_t k = 0; k < table[i].params.size(); ++k) {
      EXPECT_EQ(listed["params"][k]["name"], table[i].params[k].name);
      EXPECT_EQ(listed["params"][k]["required"], table[i].params[k].required);
    }
  }
  EXPECT_EQ(info["methods"][4]["params"][1],
            (Json{{"name", "base_dir"}, {"type", "string"}, {"required", false}}));
}

TEST(MethodTable, EveryEntryIsAnsweredAndOtherNamesAreNotFound)
{
  DaemonFixture f(test_name());
  f.start();
  auto c = f.client();
  for (const auto& method : Daemon::methods()) {
    int code = 0;
    try {
      (void)c->call(method.name, Json::object());
    } catch (const RpcError& e) {
      code = static_cast<int>(e.code());
    }
    EXPECT_NE(code, static_cast<int>(ErrorCode::method_not_found)) << method.name;
  }
  try {
    (void)c->call("job.delete", Json{{"id", "j1"}});
    FAIL() << "an unknown method was answered";
  } catch (const RpcError& e) {
    EXPECT_EQ(e.code(), ErrorCode::method_not_found);
    EXPECT_STREQ(e.what(), "unknown method \"job.delete\"");
  }
}

TEST(MethodTable, ParamsAreCheckedAgainstTheSpecNamingTheField)
{
  DaemonFixture f(test_name());
  f.start();
  auto c = f.client();
  auto error_of = [&](std::string_view method, const Json& params) {
    try {
      (void)c->call(method, params);
    } catch (const RpcError& e) {
      EXPECT_EQ(e.code(), ErrorCode::invalid_params) << e.what();
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(error_of("machine.status", Json{{"verbose", true}}), "params.verbose: unknown key");
  EXPECT_EQ(error_of("job.get", Json::object()), "params.id: missing");
  EXPECT_EQ(error_of("operator.confirm", Json{{"id", "j"}, {"step", 3}}),
            "params.step: expected a string, got number");
  EXPECT_EQ(error_of("events.subscribe", Json{{"topics", {"job", "jobs"}}}),
            "params.topics[1]: \"jobs\" is not one of job, machine, prompt");
  EXPECT_EQ(error_of("job.list", Json{{"state", "lost"}}), "params.state: \"lost\" is not a job state");
  EXPECT_EQ(error_of("job.submit", Json{{"job", f.job_object()}, {"base_dir", "rel"}}),
            "params.base_dir: must be an absolute path");
}
