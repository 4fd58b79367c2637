#include "thermoform/base/strict_json.hpp"

#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <functional>

#include <gtest/gtest.h>

namespace thermoform::base {
namespace {

/// The message of the JsonError `read` throws, or "(accepted)".
std::string error_of(const std::function<void()>& read)
{
  try {
    read();
  } catch (const JsonError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(StrictJson, ReadsTypedValuesAndDefaults)
{
  const Json doc{{"period", 2.5}, {"count", 3}, {"on", true}, {"name", "x"}};
  ObjectReader r(doc, "a.json");
  EXPECT_DOUBLE_EQ(r.number("period", {1.0, 10.0}), 2.5);
  EXPECT_EQ(r.integer("count"), 3);
  EXPECT_DOUBLE_EQ(r.number("count"), 3.0) << "an integer is a number";
  EXPECT_TRUE(r.boolean("on"));
  EXPECT_EQ(r.string("name"), "x");
  EXPECT_DOUBLE_EQ(r.number_or("absent", 7.0, {0.0, 1.0}), 7.0) << "a default is not range-checked";
  EXPECT_EQ(r.integer_or("absent", -4), -4);
  EXPECT_FALSE(r.boolean_or("absent", false));
  EXPECT_EQ(r.string_or("absent", "d"), "d");
  EXPECT_FALSE(r.optional_string("absent"));
  EXPECT_FALSE(r.contains("absent"));
  EXPECT_NO_THROW(r.finish());
}

TEST(StrictJson, WrongTypesNameTheFileTheFieldAndBothTypes)
{
  const Json doc{{"n", "fast"}, {"i", 1.5}, {"b", 1}, {"s", 3}, {"o", Json::array()}};
  ObjectReader r(doc, "a.json");
  EXPECT_EQ(error_of([&] { (void)r.number("n"); }), "a.json: n: expected a number, got string");
  EXPECT_EQ(error_of([&] { (void)r.integer("i"); }), "a.json: i: expected an integer, got number");
  EXPECT_EQ(error_of([&] { (void)r.boolean_or("b", true); }), "a.json: b: expected a boolean, got number");
  EXPECT_EQ(error_of([&] { (void)r.optional_string("s"); }), "a.json: s: expected a string, got number");
  EXPECT_EQ(error_of([&] { (void)r.object("o"); }), "a.json: o: expected an object, got array");
  const Json array = Json::array();
  EXPECT_EQ(error_of([&] { ObjectReader top(array, "a.json"); }), "a.json: expected an object, got array");
}

TEST(StrictJson, RangesAreClosedAndNamed)
{
  const Json doc{{"scale", 0.5}, {"top", 1000}, {"port", 0}, {"huge", 18446744073709551615ULL}};
  ObjectReader r(doc, "a.json");
  EXPECT_EQ(error_of([&] {
              (void)r.number("scale", {1.0, 1000.0});
            }),
            "a.json: scale: 0.5 is outside [1, 1000]");
  EXPECT_DOUBLE_EQ(r.number("top", {1.0, 1000.0}), 1000.0) << "the bounds are inside";
  EXPECT_EQ(error_of([&] {
              (void)r.integer_or("port", 502, {1, 65535, "a TCP port"});
            }),
            "a.json: port: 0 is not a TCP port (outside [1, 65535])");
  EXPECT_EQ(error_of([&] {
              (void)r.integer("huge", {0, 10});
            }),
            "a.json: huge: 18446744073709551615 is outside [0, 10]")
      << "an unsigned value above int64 is not wrapped into range";
}

TEST(StrictJson, MissingAndUnknownKeys)
{
  const Json doc{{"known", 1}, {"typo", 2}};
  ObjectReader r(doc, "a.json");
  EXPECT_EQ(error_of([&] { (void)r.string("name"); }), "a.json: name: missing");
  (void)r.integer("known");
  EXPECT_EQ(error_of([&] { r.finish(); }), "a.json: typo: unknown key");
  (void)r.optional_value("typo");
  EXPECT_NO_THROW(r.finish()) << "a key read by any getter is known";
}

TEST(StrictJson, NestedObjectsAndArraysNameTheirPath)
{
  const Json doc{{"devices", {{"io", {{"port", "x"}, {"colour", "red"}}}}}, {"roots", {"/a", 3}}};
  ObjectReader top(doc, "d.json");
  ObjectReader devices = top.object("devices");
  const Json& entries = devices.entries();
  ASSERT_TRUE(entries.contains("io"));
  ObjectReader io(entries["io"], top.source(), devices.field("io"));
  EXPECT_EQ(error_of([&] { (void)io.integer("port"); }),
            "d.json: devices.io.port: expected an integer, got string");
  EXPECT_EQ(error_of([&] { io.finish(); }), "d.json: devices.io.colour: unknown key");
  EXPECT_EQ(error_of([&] { (void)top.optional_strings("roots"); }),
            "d.json: roots[1]: expected a string, got number");
  EXPECT_EQ(error_of([&] { io.fail("must not be empty"); }), "d.json: devices.io: must not be empty");
  try {
    io.fail("host", "must not be empty");
  } catch (const JsonError& e) {
    EXPECT_EQ(e.source(), "d.json");
    EXPECT_EQ(e.field(), "devices.io.host");
    EXPECT_EQ(e.problem(), "must not be empty");
  }
}

TEST(StrictJson, WithoutASourceTheFieldPathLeads)
{
  const Json doc{{"model", 3}};
  ObjectReader job(doc, "", "job");
  EXPECT_EQ(error_of([&] { (void)job.string("model"); }), "job.model: expected a string, got number");
  const Json five(5);
  EXPECT_EQ(error_of([&] { ObjectReader r(five, "", "job"); }), "job: expected an object, got number");
}

TEST(StrictJson, TypesHaveANameAndAMessageName)
{
  EXPECT_EQ(name_of(JsonType::string_array), "string_array");
  EXPECT_EQ(describe(JsonType::integer), "an integer");
  EXPECT_EQ(describe(JsonType::boolean), "a boolean");
  EXPECT_EQ(describe(JsonType::string_array), "an array of strings");
}

TEST(StrictJson, ChoicesListTheAllowedValues)
{
  const Json doc{{"level", "loud"}};
  ObjectReader r(doc, "a.json");
  EXPECT_EQ(error_of([&] {
              (void)r.choice_or("level", "info", {"debug", "info"});
            }),
            "a.json: level: \"loud\" is not one of debug, info");
  EXPECT_EQ(r.choice_or("other", "info", {"debug", "info"}), "info");
}

TEST(StrictJson, CheckValidatesDeclaredFieldsAtOnce)
{
  static constexpr std::array<FieldSpec, 3> fields{{{"id", JsonType::string, true},
                                                    {"follow", JsonType::boolean, false},
                                                    {"topics", JsonType::string_array, false}}};
  auto check = [](const Json& params) {
    return error_of([&] { ObjectReader(params, "", "params").check(fields); });
  };
  EXPECT_EQ(check(Json{{"id", "j1"}}), "(accepted)");
  EXPECT_EQ(check(Json{{"id", "j1"}, {"pad", 1}}), "params.pad: unknown key");
  EXPECT_EQ(check(Json::object()), "params.id: missing");
  EXPECT_EQ(check(Json{{"id", 5}}), "params.id: expected a string, got number");
  EXPECT_EQ(check(Json{{"id", "j"}, {"topics", {"a", 1}}}),
            "params.topics[1]: expected a string, got number");
  const Json params{{"id", "j1"}, {"follow", true}};
  ObjectReader checked(params, "", "params");
  checked.check(fields);
  EXPECT_NO_THROW(checked.finish()) << "checked fields count as read";
}

TEST(StrictJson, ParseErrorsNameTheLineAndColumn)
{
  const std::string message =
      error_of([] { (void)parse_json_text("{\n  \"a\": 1,\n  \"b\": }\n", "p.json"); });
  EXPECT_TRUE(message.starts_with("p.json: line 3, column 8: not valid JSON (")) << message;
  EXPECT_EQ(message.find("[json.exception"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

TEST(StrictJson, ADuplicateKeyIsAnErrorNamingItsPath)
{
  EXPECT_EQ(error_of([] { (void)parse_json_text(R"({"a": {"b": 1, "b": 2}})", "d.json"); }),
            "d.json: a.b: appears twice");
  EXPECT_EQ(error_of([] { (void)parse_json_text(R"({"l": [1, {"x": 1}, {"y": 1, "y": 2}]})", "d.json"); }),
            "d.json: l[2].y: appears twice");
  EXPECT_NO_THROW((void)parse_json_text(R"({"a": {"b": 1}, "c": {"b": 2}})", "d.json"))
      << "the same key in two objects is fine";
}

TEST(StrictJson, FilesNameThemselves)
{
  EXPECT_EQ(error_of([] { (void)read_json_file("/nonexistent/x.json"); }),
            "/nonexistent/x.json: no such file");
  const auto path = std::filesystem::temp_directory_path() / ("tf_strict_json_" + std::to_string(::getpid()));
  std::ofstream(path) << "{\"k\": [1, 2]}";
  EXPECT_EQ(read_json_file(path), (Json{{"k", {1, 2}}}));
  std::ofstream(path) << "{\"k\": ";
  EXPECT_TRUE(error_of([&] { (void)read_json_file(path); }).starts_with(path.string() + ": line 1, column"));
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace thermoform::base
